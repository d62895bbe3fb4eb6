#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace defrecon {

// Options every tool has: --help, --version, -q/--quiet, -j/--threads.
struct CommonOptions {
  bool quiet = false;
  int threads = 0;
};

// Parses, applies the common options, runs `run` and maps the outcome to an exit code:
// its return value on success, 1 on defrecon::Error (message on stderr, prefixed with the
// tool's name), 2 on a usage error. `define` adds the tool's own options and subcommands.
int RunTool(const std::string& name, const std::string& description, int argc, char** argv,
            const std::function<void(CLI::App&)>& define, const std::function<int()>& run);

// The end of a batch: prints each item's error ("tool: error: ..."), then "N of M <noun>
// failed"; returns the exit code (1 when any failed). Empty strings are successes.
int ReportBatch(const std::string& tool, const std::vector<std::string>& errors,
                const std::string& noun);

// Checks of numeric options whose failure says what was expected (CLI11's NonNegativeNumber
// and PositiveNumber print the range up to the largest double).
extern const CLI::Validator kAtLeastZero;
extern const CLI::Validator kAboveZero;

// The options a tool that reads images shares with the others that do.
struct SiftCliOptions {
  int max_features = 8000;
  int max_image_size = 3200;
};
void AddSiftOptions(CLI::App& app, SiftCliOptions& options);

}  // namespace defrecon
