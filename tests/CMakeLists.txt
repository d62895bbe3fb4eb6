# Tool-level tests: each tests/<topic>_test.cc runs the real executables on real files.
file(GLOB tool_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(source ${tool_tests})
  get_filename_component(name ${source} NAME_WE)
  defrecon_test(${name} SOURCES ${source} DEPS defrecon_reconstruction defrecon_objects)
  # The tools must exist before these run.
  add_dependencies(${name} all_tools)
endforeach()
