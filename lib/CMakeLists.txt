# Modules in dependency order: a module links only the ones above it.
function(defrecon_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS;TEST_DEPS" ${ARGN})
  add_library(defrecon_${name} STATIC ${M_SOURCES})
  target_include_directories(defrecon_${name} PUBLIC ${PROJECT_SOURCE_DIR}/lib)
  target_link_libraries(defrecon_${name} PUBLIC ${M_DEPS} PRIVATE defrecon_warnings)
  # Unit tests beside the code: lib/<module>/<x>_test.cc, one executable per module.
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
  if(tests)
    defrecon_test(${name}_test SOURCES ${tests} DEPS defrecon_${name} ${M_TEST_DEPS})
  endif()
endfunction()

add_subdirectory(util)
add_subdirectory(geometry)
add_subdirectory(features)
add_subdirectory(objectdb)
add_subdirectory(objects)
# Modules of later issues, in dependency order.
foreach(later results recognition synthesis warp sft reconstruction meshing sfm)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${later}/CMakeLists.txt)
    add_subdirectory(${later})
  endif()
endforeach()
