#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>

namespace defrecon {

// A whole file mapped read-only into memory. Processes that map the same file share one copy
// in the page cache, and only the pages a process touches are read.
class MappedFile {
 public:
  // Fails naming the file when it cannot be opened or mapped.
  static std::shared_ptr<const MappedFile> Open(const std::filesystem::path& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const unsigned char* data() const { return data_; }
  size_t size() const { return size_; }
  const std::filesystem::path& path() const { return path_; }
  // Drops the process's view of the whole pages inside [begin, begin + bytes) (they stay in
  // the page cache and are read again if touched): bounds the resident memory of a reader
  // that goes through a large part of the file once.
  void Release(const void* begin, size_t bytes) const;

 private:
  MappedFile() = default;
  std::filesystem::path path_;
  const unsigned char* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace defrecon
