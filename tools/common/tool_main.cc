#include "common/tool_main.h"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <opencv2/core/utility.hpp>
#include <string>

#include "util/error.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/version.h"

namespace defrecon {
namespace {

// A check that the option's value is a number for which `ok` holds, else "expected <what>,
// got '<value>'".
CLI::Validator NumberCheck(const std::function<bool(double)>& ok, const std::string& what) {
  return CLI::Validator(
      [ok, what](std::string& value) -> std::string {
        double number = 0;
        size_t used = 0;
        try {
          number = std::stod(value, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == value.size() && used > 0 && ok(number)) return "";
        return "expected " + what + ", got '" + value + "'";
      },
      what);
}

}  // namespace

const CLI::Validator kAtLeastZero = NumberCheck([](double v) { return v >= 0; }, "0 or more");
const CLI::Validator kAboveZero = NumberCheck([](double v) { return v > 0; }, "more than 0");

int RunTool(const std::string& name, const std::string& description, int argc, char** argv,
            const std::function<void(CLI::App&)>& define, const std::function<int()>& run) {
  CLI::App app(description, name);
  CommonOptions common;
  app.set_version_flag("--version", name + " (defrecon) " + kVersion);
  app.add_flag("-q,--quiet", common.quiet, "Only errors on stderr (for scripts)");
  app.add_option("-j,--threads", common.threads,
                 "Worker threads (default: $DEFRECON_THREADS, else all cores)")
      ->check(kAtLeastZero);
  define(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const Error& e) {  // an option's value refused by its own parser
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
    return 2;
  }
  SetQuiet(common.quiet);
  if (common.threads == 0) {
    if (const char* env = std::getenv("DEFRECON_THREADS"); env && *env) {
      char* end = nullptr;
      const long n = std::strtol(env, &end, 10);
      if (*end || n < 0 || n > 4096) {
        std::fprintf(stderr, "%s: error: DEFRECON_THREADS: expected a thread count, got \"%s\"\n",
                     name.c_str(), env);
        return 2;
      }
      common.threads = static_cast<int>(n);
    }
  }
  ThreadLimit limit(common.threads);
  // OpenCV's own pool (TBB here) gets the same share, so a tool under 'make -jN' with
  // -j cores/N never runs more threads than its share (0 would mean serial to OpenCV).
  if (common.threads > 0) cv::setNumThreads(common.threads);
  try {
    return run();
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", name.c_str(), e.what());
    return 1;
  }
}

int ReportBatch(const std::string& tool, const std::vector<std::string>& errors,
                const std::string& noun) {
  size_t failed = 0;
  for (const std::string& e : errors) {
    if (e.empty()) continue;
    std::fprintf(stderr, "%s: error: %s\n", tool.c_str(), e.c_str());
    ++failed;
  }
  if (!failed) return 0;
  std::fprintf(stderr, "%s: %zu of %zu %s failed\n", tool.c_str(), failed, errors.size(),
               noun.c_str());
  return 1;
}

void AddSiftOptions(CLI::App& app, SiftCliOptions& options) {
  app.add_option("--max-features", options.max_features,
                 "Strongest SIFT features kept per image (0: all)")
      ->capture_default_str();
  app.add_option("--max-image-size", options.max_image_size,
                 "Downscale images whose longer side exceeds this before detection")
      ->capture_default_str();
}

}  // namespace defrecon
