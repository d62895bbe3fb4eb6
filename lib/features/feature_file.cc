#include "features/feature_file.h"

#include <cmath>
#include <cstring>

#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

constexpr char kMagic[8] = {'D', 'R', 'F', 'E', 'A', 'T', 0, 0};
constexpr size_t kHeaderSize = 8 + 5 * 4;

void PutU32(std::string& out, uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); }

uint32_t GetU32(const std::string& in, size_t offset) {
  uint32_t v;
  std::memcpy(&v, in.data() + offset, 4);
  return v;
}

}  // namespace

void WriteFeatureFile(const std::filesystem::path& path, const Features& f) {
  std::string out(kMagic, 8);
  PutU32(out, kFeatureFileVersion);
  PutU32(out, static_cast<uint32_t>(f.keypoints.size()));
  PutU32(out, static_cast<uint32_t>(f.image_width));
  PutU32(out, static_cast<uint32_t>(f.image_height));
  PutU32(out, kDescriptorDim);
  static_assert(sizeof(Keypoint) == 16, "Keypoint is four packed floats");
  out.append(reinterpret_cast<const char*>(f.keypoints.data()), f.keypoints.size() * 16);
  out.append(reinterpret_cast<const char*>(f.descriptors.data()),
             static_cast<size_t>(f.descriptors.size()));
  WriteFileAtomic(path, out);
}

Features ReadFeatureFile(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string in = ReadFile(path);
  if (in.size() < kHeaderSize || std::memcmp(in.data(), kMagic, 8) != 0)
    Fail(where, "", "not a defrecon feature file (bad magic)");
  const uint32_t version = GetU32(in, 8);
  if (version != kFeatureFileVersion)
    Fail(where, "version",
         "expected " + std::to_string(kFeatureFileVersion) + ", got " + std::to_string(version) +
             " (re-extract the features)");
  const uint32_t count = GetU32(in, 12);
  if (GetU32(in, 24) != kDescriptorDim) Fail(where, "descriptor_dim", "expected 128");
  const size_t expected = kHeaderSize + size_t(count) * (16 + kDescriptorDim);
  if (in.size() != expected)
    Fail(where, "size",
         "expected " + std::to_string(expected) + " bytes for " + std::to_string(count) +
             " features, got " + std::to_string(in.size()));
  // Checked before the cast: an image is at most 200 megapixels (imageio), so no side
  // reaches 2^20 in a sane file, and 2^31 would turn negative as an int.
  if (GetU32(in, 16) > (1u << 20) || GetU32(in, 20) > (1u << 20))
    Fail(where, "image_width/height", "expected at most 1048576 pixels a side");
  Features f;
  f.image_width = static_cast<int>(GetU32(in, 16));
  f.image_height = static_cast<int>(GetU32(in, 20));
  f.keypoints.resize(count);
  // Not for none (an image without features): memcpy to a null pointer is undefined.
  if (count) std::memcpy(f.keypoints.data(), in.data() + kHeaderSize, size_t(count) * 16);
  for (uint32_t i = 0; i < count; ++i) {
    const Keypoint& k = f.keypoints[i];
    if (!(std::isfinite(k.x) && std::isfinite(k.y) && std::abs(k.x) < 1e7 && std::abs(k.y) < 1e7 &&
          std::isfinite(k.scale) && k.scale >= 0 && k.scale < 1e7 && std::isfinite(k.orientation)))
      Fail(where, "keypoints[" + std::to_string(i) + "]",
           "non-finite or absurd position, scale or orientation (re-extract the features)");
  }
  f.descriptors.resize(count, kDescriptorDim);
  if (count)
    std::memcpy(f.descriptors.data(), in.data() + kHeaderSize + size_t(count) * 16,
                size_t(count) * kDescriptorDim);
  return f;
}

}  // namespace defrecon
