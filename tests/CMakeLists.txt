# Tool-level tests: each tests/<topic>_test.cc runs the real executables on real files.
file(GLOB tool_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(source ${tool_tests})
  get_filename_component(name ${source} NAME_WE)
  # A file with a "<Suite>SharedSetup" case shares that setup among its cases.
  file(STRINGS ${source} shared REGEX "SharedSetup, Prepare")
  set(shared_setup)
  if(shared)
    set(shared_setup SHARED_SETUP)
  endif()
  defrecon_test(${name} ${shared_setup} SOURCES ${source}
                DEPS defrecon_reconstruction defrecon_objects)
  # The tools must exist before these run.
  add_dependencies(${name} all_tools)
endforeach()
