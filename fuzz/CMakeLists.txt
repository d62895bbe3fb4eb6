# libFuzzer targets, one per reader of a file format (DEFRECON_FUZZ=ON, clang; `make fuzz`).
# fuzz_target.cc holds what they share: the entry point, which takes defrecon::Error as the
# expected refusal of bad input, and the scratch files. `cmake --build <dir> --target fuzzers`
# builds them and only the modules they link.
add_library(defrecon_fuzz_target OBJECT fuzz_target.cc)
target_link_libraries(defrecon_fuzz_target PUBLIC defrecon_util PRIVATE defrecon_warnings)

add_custom_target(fuzzers)
function(defrecon_fuzzer name)
  add_executable(fuzz_${name} fuzz_${name}.cc)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN} defrecon_fuzz_target defrecon_warnings)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzzers fuzz_${name})
endfunction()

defrecon_fuzzer(manifest defrecon_objects)
defrecon_fuzzer(camera defrecon_geometry)
defrecon_fuzzer(hypotheses defrecon_recognition)
defrecon_fuzzer(warp defrecon_warp)
defrecon_fuzzer(result defrecon_results)
defrecon_fuzzer(features defrecon_features)
defrecon_fuzzer(template defrecon_objects)
defrecon_fuzzer(index defrecon_recognition)
defrecon_fuzzer(objectdb defrecon_recognition defrecon_objectdb)
defrecon_fuzzer(image defrecon_imageio)
defrecon_fuzzer(ply defrecon_geometry)
