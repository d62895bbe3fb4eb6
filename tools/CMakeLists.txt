# Thin executables: parse options, call lib/, write files.
add_library(defrecon_toolkit STATIC common/tool_main.cc)
target_include_directories(defrecon_toolkit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(defrecon_toolkit PUBLIC defrecon_util CLI11::CLI11 opencv_core
                                       PRIVATE defrecon_warnings)

# Tool-level tests depend on this, so every executable is built before they run.
add_custom_target(all_tools)

# One source per executable: tools/<name>.cc, linked with the lib/ modules it names.
function(defrecon_tool name)
  add_executable(${name} ${name}.cc)
  add_dependencies(all_tools ${name})
  target_link_libraries(${name} PRIVATE defrecon_toolkit ${ARGN} defrecon_warnings)
  install(TARGETS ${name} RUNTIME DESTINATION bin)
  # The tools of the package, each with its man page (packaging/Packaging.cmake).
  set_property(GLOBAL APPEND PROPERTY DEFRECON_TOOLS ${name})
endfunction()

defrecon_tool(objectdb defrecon_objects defrecon_objectdb)
defrecon_tool(sfm-template defrecon_sfm)
defrecon_tool(mesh-and-flatten defrecon_meshing defrecon_objectdb)
defrecon_tool(synth-scene defrecon_synthesis)
defrecon_tool(index-vocab defrecon_recognition)
defrecon_tool(recognize defrecon_recognition)
defrecon_tool(evaluate defrecon_results)
defrecon_tool(detect-warp defrecon_warp)
defrecon_tool(reconstruct defrecon_reconstruction defrecon_features)
target_sources(reconstruct PRIVATE common/reconstruction_options.cc)
# The report copies three.js and its viewer from the build's share/defrecon/report.
defrecon_tool(report defrecon_report)
add_dependencies(report report_web)
