cmake_minimum_required(VERSION 3.22)
project(defrecon VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(DEFRECON_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(DEFRECON_BUILD_TESTS "Build the unit and command-line tests" ON)
option(DEFRECON_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(DEFRECON_SANITIZE)
  # Everything of ours, tools included, so the command-line tests run sanitized code too.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  # Eigen stops trusting malloc's alignment under ASan and offsets its blocks, while Debian's
  # Ceres (not sanitized) frees them with plain free: keep one allocation scheme for both.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  add_link_options(-fsanitize=address,undefined)
endif()
option(DEFRECON_FUZZ "Build the libFuzzer targets of the file readers in fuzz/ (clang only)" OFF)
if(DEFRECON_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DEFRECON_FUZZ needs clang: CC=clang CXX=clang++ cmake -S . -B build-fuzz ...")
  endif()
  # Everything of ours instrumented for libFuzzer's coverage and sanitized; only fuzz/'s
  # executables link libFuzzer itself (-fsanitize=fuzzer, which brings its main()).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)  # as for DEFRECON_SANITIZE
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d flann)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)  # SHA-256 of object sources
find_package(Ceres REQUIRED)

add_library(defrecon_warnings INTERFACE)
target_compile_options(defrecon_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                   -Wnon-virtual-dtor)
if(DEFRECON_WERROR)
  target_compile_options(defrecon_warnings INTERFACE -Werror)
  if(DEFRECON_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12's flow analysis on ASan-instrumented code reports uninitialized reads inside
    # libstdc++ (std::regex, std::function) that the plain build does not: not ours to fix.
    target_compile_options(defrecon_warnings INTERFACE -Wno-error=maybe-uninitialized)
  endif()
endif()

# Every executable lands here, so pipelines find them through one BIN folder.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(DEFRECON_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# Unit tests live beside their code (lib/<module>/x_test.cc, COLMAP's habit); tool-level
# tests in tests/. Each becomes one CTest entry per GoogleTest case.
function(defrecon_test name)
  if(NOT DEFRECON_BUILD_TESTS)
    return()
  endif()
  # SHARED_SETUP: the cases of suites "<Suite>SharedSetup" prepare what the other cases read
  # (tests/support/testing.h); they run once, first, as a CTest fixture.
  cmake_parse_arguments(T "SHARED_SETUP" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # Tests may read and write images with OpenCV itself, as an independent reference.
  target_link_libraries(${name} PRIVATE ${T_DEPS} defrecon_testing GTest::gtest_main opencv_imgcodecs
                                        defrecon_warnings)
  set(environment "DEFRECON_BIN=${CMAKE_BINARY_DIR}/bin")
  if(T_SHARED_SETUP)
    add_test(NAME ${name}.SharedSetup COMMAND ${name} --gtest_filter=*SharedSetup.*)
    set_tests_properties(${name}.SharedSetup PROPERTIES FIXTURES_SETUP ${name}_shared
                                                        ENVIRONMENT ${environment})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER -*SharedSetup.*
                         PROPERTIES ENVIRONMENT ${environment} FIXTURES_REQUIRED ${name}_shared)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT ${environment})
  endif()
endfunction()

if(DEFRECON_BUILD_TESTS)
  add_subdirectory(tests/support)
endif()
add_subdirectory(lib)
add_subdirectory(tools)
add_subdirectory(bench)
if(DEFRECON_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(DEFRECON_FUZZ)
  add_subdirectory(fuzz)
endif()

install(DIRECTORY schemas/ DESTINATION share/defrecon/schemas)
# bin.mk: written by the installation for the prefix (packaging/Packaging.cmake), never copied.
install(DIRECTORY pipelines/ DESTINATION share/defrecon/pipelines PATTERN bin.mk EXCLUDE)
# Man pages, copyright, changelog, and 'make package' (the Debian package, CPack).
include(packaging/Packaging.cmake)
