#include "util/progress.h"

#include <atomic>
#include <cstdio>

namespace defrecon {
namespace {
std::atomic<bool> g_quiet{false};
std::mutex g_stderr_mutex;
}  // namespace

void SetQuiet(bool quiet) { g_quiet = quiet; }
bool IsQuiet() { return g_quiet; }

void Info(const std::string& message) {
  if (g_quiet) return;
  std::lock_guard<std::mutex> lock(g_stderr_mutex);
  std::fprintf(stderr, "%s\n", message.c_str());
}

void Warn(const std::string& message) {
  if (g_quiet) return;
  std::lock_guard<std::mutex> lock(g_stderr_mutex);
  std::fprintf(stderr, "warning: %s\n", message.c_str());
}

Progress::Progress(std::string label, size_t total)
    : label_(std::move(label)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

double Progress::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::Step(const std::string& item) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++done_;
  if (total_ <= 1) return;  // a single item reports itself
  const auto now = std::chrono::steady_clock::now();
  if (done_ < total_ && now - last_print_ < std::chrono::milliseconds(250)) return;
  last_print_ = now;
  char line[256];
  std::snprintf(line, sizeof(line), "%s: %zu/%zu%s%s, %.1f s", label_.c_str(), done_, total_,
                item.empty() ? "" : " ", item.c_str(), ElapsedSeconds());
  Info(line);
}

void Progress::Done() {
  if (total_ <= 1) return;
  char line[256];
  std::snprintf(line, sizeof(line), "%s: done, %zu item(s) in %.2f s", label_.c_str(), done_,
                ElapsedSeconds());
  Info(line);
}

}  // namespace defrecon
