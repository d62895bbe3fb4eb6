#pragma once

#include <filesystem>
#include <string>

namespace defrecon::testing {

// A fresh, empty folder under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs one of the project's executables (from the build's bin folder) with `args` through
// the shell; arguments are passed as written, so quote paths with spaces.
CommandResult RunTool(const std::string& tool, const std::string& args);

// Runs a shell command line (stdout and stderr captured), e.g. a make pipeline.
CommandResult RunShell(const std::string& command);

// The build's folder of executables (what pipelines take as BIN).
std::filesystem::path BinDir();

// The repository's source folder and a file of sample_data/.
std::filesystem::path SourceDir();
std::filesystem::path SampleData(const std::string& relative);

// Byte-for-byte contents, for "the database is unchanged" checks.
std::string FileBytes(const std::filesystem::path& path);

}  // namespace defrecon::testing
