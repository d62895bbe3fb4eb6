#include "sfm/colmap_runner.h"

#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <deque>
#include <fstream>
#include <sstream>

#include "util/error.h"

namespace defrecon {
namespace {

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

std::filesystem::path FindColmap(const std::string& hint, const std::string& where) {
  if (hint.find('/') != std::string::npos) {
    if (access(hint.c_str(), X_OK) == 0) return hint;
    Fail(where, "--colmap", hint + " is not an executable file");
  }
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::filesystem::path candidate = std::filesystem::path(dir.empty() ? "." : dir) / hint;
    if (access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  Fail(where, "",
       "COLMAP executable \"" + hint +
           "\" not found on PATH (install the Debian package colmap, or pass "
           "--colmap /path/to/colmap)");
}

std::string FullFileSystem(const std::filesystem::path& dir) {
  constexpr unsigned long long kNeeded = 64ull << 20;
  struct statvfs fs {};
  if (::statvfs(dir.c_str(), &fs) != 0) return "";
  const unsigned long long free = static_cast<unsigned long long>(fs.f_bavail) * fs.f_frsize;
  if (free >= kNeeded) return "";
  return "the file system of " + dir.string() + " is full (" + std::to_string(free >> 10) +
         " KiB free): free some space or choose another work folder";
}

std::string TailOfFile(const std::filesystem::path& file, int lines) {
  std::ifstream in(file);
  std::deque<std::string> tail;
  std::string line;
  while (std::getline(in, line)) {
    tail.push_back(line);
    if (static_cast<int>(tail.size()) > lines) tail.pop_front();
  }
  std::string out;
  for (const std::string& l : tail) out += "\n    | " + l;
  return out;
}

void RunColmap(const std::filesystem::path& colmap, const std::string& command,
               const std::vector<std::string>& args, const std::filesystem::path& log,
               const std::string& where) {
  std::string line = ShellQuote(colmap.string()) + " " + command;
  for (const std::string& a : args) line += " " + ShellQuote(a);
  {
    std::ofstream out(log, std::ios::app);
    out << "$ " << line << "\n";
  }
  const int status = std::system((line + " >> " + ShellQuote(log.string()) + " 2>&1").c_str());
  const int code = status == -1        ? -1
                   : WIFEXITED(status) ? WEXITSTATUS(status)
                                       : 128 + WTERMSIG(status);
  if (code != 0)
    Fail(where, "",
         "colmap " + command + " failed (exit " + std::to_string(code) + "); " + log.string() +
             " ends:" + TailOfFile(log, 12));
}

}  // namespace defrecon
