#include "util/files.h"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>

#include "util/error.h"

namespace defrecon {

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path.string(), "", "cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) Fail(path.string(), "", "read error");
  return buffer.str();
}

std::vector<unsigned char> ReadBinaryFile(const fs::path& path) {
  const std::string s = ReadFile(path);
  return std::vector<unsigned char>(s.begin(), s.end());
}

namespace {

// This machine's name as it goes into temporary names (letters, digits and '-').
const std::string& HostTag() {
  static const std::string tag = [] {
    char host[256] = {};
    if (gethostname(host, sizeof(host) - 1) != 0) return std::string("host");
    std::string t;
    for (const char* c = host; *c; ++c)
      if (std::isalnum(static_cast<unsigned char>(*c)) || *c == '-') t += *c;
    return t.empty() ? std::string("host") : t;
  }();
  return tag;
}

// ".<name>.tmp-<host>-": the prefix of this machine's temporaries for `path`.
std::string TemporaryPrefix(const fs::path& path) {
  return "." + path.filename().string() + ".tmp-" + HostTag() + "-";
}

}  // namespace

fs::path TemporarySibling(const fs::path& path) {
  static std::atomic<int> counter{0};
  return path.parent_path() /
         (TemporaryPrefix(path) + std::to_string(getpid()) + "-" + std::to_string(counter++));
}

namespace {

// A killed process stays a zombie until its parent reaps it, which a re-run started right
// after the kill can see: a zombie is gone too. Unsure (no permission) counts as alive.
bool ProcessLives(pid_t pid) {
  if (::kill(pid, 0) != 0) return errno != ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;
  const size_t end = line.rfind(')');  // "pid (comm) state ...", comm may hold spaces
  return end == std::string::npos || end + 2 >= line.size() ||
         (line[end + 2] != 'Z' && line[end + 2] != 'X');
}

}  // namespace

// Another machine's temporaries (a cluster sharing WORK) are not touched: their pids mean
// nothing here.
void RemoveDeadTemporaries(const fs::path& folder) {
  static std::mutex mutex;
  static std::set<std::string> scanned;
  const fs::path dir = folder.empty() ? fs::path(".") : folder;
  {
    std::lock_guard<std::mutex> lock(mutex);
    std::error_code ec;
    if (!scanned.insert(fs::absolute(dir, ec).string()).second) return;
  }
  const std::string marker = ".tmp-" + HostTag() + "-";
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const size_t at = name.find(marker);
    if (name.rfind('.', 0) != 0 || at == std::string::npos) continue;
    const long pid = std::strtol(name.c_str() + at + marker.size(), nullptr, 10);
    if (pid <= 0 || pid == getpid()) continue;
    if (ProcessLives(static_cast<pid_t>(pid))) continue;
    std::error_code ignored;
    fs::remove_all(it->path(), ignored);
  }
}

namespace {

// Writes through a temporary sibling (extension kept last, for writers choosing a format by
// it), then moves it into place with `place`; the temporary never outlives a failure.
void WriteThroughTemporary(const fs::path& path,
                           const std::function<void(const fs::path& tmp)>& write,
                           const std::function<void(const fs::path& tmp)>& place) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  RemoveDeadTemporaries(path.parent_path());
  fs::path tmp = TemporarySibling(path);
  tmp += path.extension();
  try {
    write(tmp);
    place(tmp);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

}  // namespace

void WriteAtomic(const fs::path& path, const std::function<void(const fs::path& tmp)>& write) {
  WriteThroughTemporary(path, write, [&](const fs::path& tmp) { fs::rename(tmp, path); });
}

void WriteAtomicUnsynced(const fs::path& path,
                         const std::function<void(const fs::path& tmp)>& write) {
  WriteThroughTemporary(path, write, [&](const fs::path& tmp) {
    std::error_code ec;
    if (fs::exists(path, ec) &&
        ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_EXCHANGE) == 0) {
      fs::remove(tmp, ec);  // now the old file
      return;
    }
    fs::rename(tmp, path);  // no file yet, or a filesystem without exchange (NFS)
  });
}

void WriteFileAtomic(const fs::path& path, const std::string& contents) {
  WriteAtomic(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) Fail(tmp.string(), "", "cannot open for writing");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.close();
    if (!out) Fail(tmp.string(), "", "write error (disk full?)");
  });
}

std::string PercentEncode(const std::string& text, const std::string& keep) {
  std::string out;
  for (const unsigned char c : text) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' ||
        keep.find(static_cast<char>(c)) != std::string::npos) {
      out += static_cast<char>(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof(hex), "%%%02X", c);
      out += hex;
    }
  }
  return out;
}

std::string ImageStem(const fs::path& image) { return image.stem().string(); }

std::string FolderName(const fs::path& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

}  // namespace defrecon

namespace defrecon {

void ReplaceDirectory(const fs::path& dir, const std::function<void(const fs::path& tmp)>& build) {
  RemoveDeadTemporaries(dir.parent_path());
  const fs::path tmp = TemporarySibling(dir);
  fs::create_directories(tmp);
  try {
    build(tmp);
    std::error_code ec;
    if (fs::exists(dir, ec) &&
        ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) == 0) {
      fs::remove_all(tmp);             // now the old folder
    } else if (fs::exists(dir, ec)) {  // a filesystem without exchange (NFS)
      const fs::path old = TemporarySibling(dir);
      fs::rename(dir, old);
      fs::rename(tmp, dir);
      fs::remove_all(old);
    } else {
      fs::rename(tmp, dir);
    }
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    throw;
  }
}

}  // namespace defrecon
