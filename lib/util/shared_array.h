#pragma once

#include <cstddef>
#include <memory>
#include <utility>
#include <vector>

namespace defrecon {

// An immutable array that either owns its elements or views memory kept alive by someone
// else (a memory-mapped index file). Copies share the elements, so a structure built from
// SharedArrays can be copied and moved without invalidating anything.
template <typename T>
class SharedArray {
 public:
  SharedArray() = default;
  explicit SharedArray(std::vector<T> values) {
    auto owned = std::make_shared<std::vector<T>>(std::move(values));
    data_ = owned->data();
    size_ = owned->size();
    keep_ = std::move(owned);
  }
  // A view of `size` elements at `data`, valid while `keep` lives.
  SharedArray(const T* data, size_t size, std::shared_ptr<const void> keep)
      : data_(data), size_(size), keep_(std::move(keep)) {}

  const T* data() const { return data_; }
  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const T& operator[](size_t i) const { return data_[i]; }
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }
  const T& back() const { return data_[size_ - 1]; }

 private:
  const T* data_ = nullptr;
  size_t size_ = 0;
  std::shared_ptr<const void> keep_;
};

}  // namespace defrecon
