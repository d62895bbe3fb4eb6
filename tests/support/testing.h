#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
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

// The command line that runs pipelines/<pipeline> (e.g. "ingest.mk") with make on this
// build's tools; variables and make options follow.
std::string PipelineCommand(const std::string& pipeline);

// The build's folder of executables (what pipelines take as BIN).
std::filesystem::path BinDir();

// The repository's source folder and a file of sample_data/.
std::filesystem::path SourceDir();
std::filesystem::path SampleData(const std::string& relative);

// Setup shared by the cases of one test executable. CTest runs every case as its own
// process, so a suite's SetUpTestSuite would run once per case; instead the case
// `<Suite>SharedSetup.Prepare` (a CTest fixture that runs first, see tests/CMakeLists.txt)
// prepares the folder `name` under the build tree, and the cases read it without writing
// to it. Run by hand, a case prepares the folder when it is missing or older than the
// tools or the test executable.
class SharedSetup {
 public:
  using PrepareFunction = std::function<void(const std::filesystem::path& dir)>;
  // Prepares the folder afresh: `prepare` fills an empty folder, then it is marked ready.
  static std::filesystem::path Prepare(const std::string& name, const PrepareFunction& prepare);
  // The ready folder, prepared first when missing or stale.
  static std::filesystem::path Get(const std::string& name, const PrepareFunction& prepare);
};

// A command's outcome kept in a folder (for a shared setup) and read back.
void SaveResult(const std::filesystem::path& dir, const std::string& name, const CommandResult& r);
CommandResult LoadResult(const std::filesystem::path& dir, const std::string& name);

// Expects `f` to throw a defrecon::Error whose message contains `expected` (a refusal naming
// its file and field); any other outcome fails the calling test.
void ExpectError(const std::function<void()>& f, const std::string& expected);

// Byte-for-byte contents, for "the database is unchanged" checks.
std::string FileBytes(const std::filesystem::path& path);

// How many times `what` occurs in `text` (overlapping occurrences included).
size_t CountOccurrences(const std::string& text, const std::string& what);

}  // namespace defrecon::testing
