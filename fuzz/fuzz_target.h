#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace defrecon::fuzz {

// What each fuzz_<reader>.cc defines: read the input through the reader. The entry point
// (fuzz_target.cc) catches defrecon::Error, the reader refusing bad input as it should, and
// nothing else: any other exception, a crash, a sanitizer report, a hang or excess memory is a
// finding.
void FuzzInput(const uint8_t* data, size_t size);

// This process's scratch folder, under $TMPDIR or else /dev/shm (else /tmp), removed at exit.
const std::filesystem::path& ScratchDir();

// Writes the bytes to ScratchDir() / relative (folders created) and returns that path: the
// readers take paths, so the input becomes a file with the name and extension they expect.
std::filesystem::path WriteInput(const std::string& relative, const uint8_t* data, size_t size);
std::filesystem::path WriteInput(const std::string& relative, const std::string& contents);

}  // namespace defrecon::fuzz
