#include "testing.h"

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <random>
#include <sstream>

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

CommandResult RunTool(const std::string& tool, const std::string& args) {
  return RunShell(std::string(DEFRECON_BIN_DIR) + "/" + tool + " " + args);
}

std::filesystem::path BinDir() { return DEFRECON_BIN_DIR; }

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

std::filesystem::path SourceDir() { return DEFRECON_SOURCE_DIR; }

std::filesystem::path SampleData(const std::string& relative) {
  return SourceDir() / "sample_data" / relative;
}

}  // namespace defrecon::testing
