add_library(defrecon_testing STATIC testing.cc)
target_include_directories(defrecon_testing PUBLIC ${PROJECT_SOURCE_DIR}/tests/support
                                                   ${PROJECT_SOURCE_DIR}/lib)
target_compile_definitions(defrecon_testing PUBLIC
  DEFRECON_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DEFRECON_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  DEFRECON_SHARED_DIR="${CMAKE_BINARY_DIR}/tests/shared")
target_link_libraries(defrecon_testing PUBLIC GTest::gtest PRIVATE defrecon_warnings)
