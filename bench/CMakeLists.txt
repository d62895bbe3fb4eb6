# Benchmarks: `make bench` builds and runs every bench_<topic> executable. Each prints its
# figures and ratios measured in the same run (never compared against fixed times).
add_custom_target(benchmarks)
function(defrecon_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} EXCLUDE_FROM_ALL ${B_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  target_compile_definitions(${name} PRIVATE DEFRECON_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             DEFRECON_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  target_link_libraries(${name} PRIVATE ${B_DEPS} opencv_imgcodecs defrecon_warnings)
  add_dependencies(benchmarks ${name} all_tools)
endfunction()

file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cc)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  # Libraries a benchmark needs: bench/<name>.deps (one target per line), else the objects stack.
  set(deps defrecon_objects)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.deps)
    file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.deps deps)
  endif()
  defrecon_bench(${name} SOURCES ${source} DEPS ${deps})
endforeach()

# Helpers of bench_scale.sh (not a benchmark by themselves).
defrecon_bench(scale_tools SOURCES scale_tools.cc DEPS defrecon_objects defrecon_objectdb)
