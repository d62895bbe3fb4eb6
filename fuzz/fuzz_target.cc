#include "fuzz_target.h"

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <system_error>

#include "util/error.h"
#include "util/parallel.h"

namespace defrecon::fuzz {
namespace {

std::filesystem::path MakeScratchDir() {
  const char* tmpdir = std::getenv("TMPDIR");
  std::string base = tmpdir && *tmpdir ? tmpdir : "/dev/shm";
  if (::access(base.c_str(), W_OK) != 0) base = "/tmp";
  std::string dir = base + "/defrecon-fuzz-XXXXXX";
  if (!::mkdtemp(dir.data())) std::abort();
  return dir;
}

struct Scratch {
  std::filesystem::path dir = MakeScratchDir();
  ~Scratch() {
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
  }
};

}  // namespace

const std::filesystem::path& ScratchDir() {
  static const Scratch scratch;
  return scratch.dir;
}

std::filesystem::path WriteInput(const std::string& relative, const uint8_t* data, size_t size) {
  const std::filesystem::path path = ScratchDir() / relative;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) std::abort();  // the harness's own failure, not the reader's
  return path;
}

std::filesystem::path WriteInput(const std::string& relative, const std::string& contents) {
  return WriteInput(relative, reinterpret_cast<const uint8_t*>(contents.data()), contents.size());
}

}  // namespace defrecon::fuzz

// One worker thread (TBB, and OpenCV through it): fuzzers run side by side on few cores.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  static const defrecon::ThreadLimit one_thread(1);
  defrecon::fuzz::ScratchDir();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    defrecon::fuzz::FuzzInput(data, size);
  } catch (const defrecon::Error&) {
    // Bad input refused with a message: what a reader must do.
  }
  return 0;
}
