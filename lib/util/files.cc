#include "util/files.h"

#include <fcntl.h>
#include <stdio.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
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

fs::path TemporarySibling(const fs::path& path) {
  static std::atomic<int> counter{0};
  const std::string name = "." + path.filename().string() + ".tmp-" + std::to_string(getpid()) +
                           "-" + std::to_string(counter++);
  return path.parent_path() / name;
}

void WriteAtomic(const fs::path& path, const std::function<void(const fs::path& tmp)>& write) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  // Keep the extension last so that writers choosing a format by extension still work.
  fs::path tmp = TemporarySibling(path);
  tmp += path.extension();
  try {
    write(tmp);
    fs::rename(tmp, path);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

void WriteAtomicUnsynced(const fs::path& path,
                         const std::function<void(const fs::path& tmp)>& write) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  fs::path tmp = TemporarySibling(path);
  tmp += path.extension();
  try {
    write(tmp);
    std::error_code ec;
    if (fs::exists(path, ec) &&
        ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_EXCHANGE) == 0) {
      fs::remove(tmp, ec);  // now the old file
      return;
    }
    fs::rename(tmp, path);  // no file yet, or a filesystem without exchange (NFS)
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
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

std::string ImageStem(const fs::path& image) { return image.stem().string(); }

std::string FolderName(const fs::path& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

}  // namespace defrecon

namespace defrecon {

void ReplaceDirectory(const fs::path& dir, const std::function<void(const fs::path& tmp)>& build) {
  const fs::path tmp = TemporarySibling(dir);
  fs::create_directories(tmp);
  try {
    build(tmp);
    if (fs::exists(dir)) {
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
