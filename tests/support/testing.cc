#include "testing.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "util/error.h"

namespace defrecon::testing {

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  std::random_device rd;
  path_ = std::filesystem::temp_directory_path() /
          ("defrecon-test-" + std::to_string(getpid()) + "-" + std::to_string(counter++) + "-" +
           std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::string FileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

size_t CountOccurrences(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

CommandResult RunTool(const std::string& tool, const std::string& args) {
  return RunShell(std::string(DEFRECON_BIN_DIR) + "/" + tool + " " + args);
}

std::filesystem::path BinDir() { return DEFRECON_BIN_DIR; }

std::string PipelineCommand(const std::string& pipeline) {
  return "make --no-print-directory -f " + (SourceDir() / "pipelines" / pipeline).string() +
         " BIN=" + BinDir().string();
}

CommandResult RunShell(const std::string& command_line) {
  TempDir dir;
  const std::string command = "( " + command_line + " ) >" + (dir / "out").string() + " 2>" +
                              (dir / "err").string() + " </dev/null";
  CommandResult r;
  const int status = std::system(command.c_str());
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = FileBytes(dir / "out");
  r.err = FileBytes(dir / "err");
  return r;
}

namespace {

namespace fs = std::filesystem;

constexpr char kReady[] = ".ready";

fs::path SharedDir(const std::string& name) { return fs::path(DEFRECON_SHARED_DIR) / name; }

void WriteBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  if (!out.flush()) throw std::runtime_error(path.string() + ": cannot write");
}

// The newest of the tools and this executable: a shared folder older than it is stale.
fs::file_time_type NewestBinary() {
  fs::file_time_type newest = fs::last_write_time("/proc/self/exe");
  for (const auto& e : fs::directory_iterator(BinDir()))
    if (e.is_regular_file()) newest = std::max(newest, e.last_write_time());
  return newest;
}

}  // namespace

fs::path SharedSetup::Prepare(const std::string& name, const PrepareFunction& prepare) {
  // Prepared in place, not renamed into place: pipelines record absolute paths.
  const fs::path dir = SharedDir(name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  prepare(dir);
  WriteBytes(dir / kReady, "");
  return dir;
}

fs::path SharedSetup::Get(const std::string& name, const PrepareFunction& prepare) {
  const fs::path dir = SharedDir(name);
  std::error_code ec;
  const auto ready = fs::last_write_time(dir / kReady, ec);
  if (!ec && ready >= NewestBinary()) return dir;
  return Prepare(name, prepare);
}

void SaveResult(const fs::path& dir, const std::string& name, const CommandResult& r) {
  WriteBytes(dir / (name + ".exit"), std::to_string(r.exit_code));
  WriteBytes(dir / (name + ".out"), r.out);
  WriteBytes(dir / (name + ".err"), r.err);
}

CommandResult LoadResult(const fs::path& dir, const std::string& name) {
  CommandResult r;
  const std::string code = FileBytes(dir / (name + ".exit"));
  r.exit_code = code.empty() ? -1 : std::stoi(code);
  r.out = FileBytes(dir / (name + ".out"));
  r.err = FileBytes(dir / (name + ".err"));
  return r;
}

void ExpectError(const std::function<void()>& f, const std::string& expected) {
  try {
    f();
    ADD_FAILURE() << "accepted; expected an error containing: " << expected;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
  }
}

std::filesystem::path SourceDir() { return DEFRECON_SOURCE_DIR; }

std::filesystem::path SampleData(const std::string& relative) {
  return SourceDir() / "sample_data" / relative;
}

}  // namespace defrecon::testing
