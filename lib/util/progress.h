#pragma once

#include <chrono>
#include <mutex>
#include <string>

namespace defrecon {

// Messages on stderr for people watching long work; --quiet silences all but errors.
void SetQuiet(bool quiet);
bool IsQuiet();
void Info(const std::string& message);
void Warn(const std::string& message);

// "tool: 3/10 items, 1.2 s" lines on stderr, thread-safe, at most a few a second.
class Progress {
 public:
  Progress(std::string label, size_t total);
  void Step(const std::string& item = "");
  // Final line with the elapsed time.
  void Done();
  double ElapsedSeconds() const;

 private:
  std::string label_;
  size_t total_;
  size_t done_ = 0;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
  std::mutex mutex_;
};

// Milliseconds since construction, for the timings_ms fields of results.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double Ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
        .count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace defrecon
