#include "report/mesh_script.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace defrecon {

std::string Base64(const void* data, size_t size) {
  static const char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t n = (uint32_t{bytes[i]} << 16) | (i + 1 < size ? bytes[i + 1] << 8 : 0) |
                       (i + 2 < size ? bytes[i + 2] : 0);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < size ? kAlphabet[n & 63] : '=';
  }
  return out;
}

namespace {

template <typename T>
std::string Base64Of(const std::vector<T>& values) {
  return Base64(values.data(), values.size() * sizeof(T));
}

// The faces' vertex indices as unsigned integers of type T.
template <typename T>
std::string IndicesOf(const TriMesh& mesh) {
  std::vector<T> indices;
  indices.reserve(mesh.NumFaces() * 3);
  for (const Eigen::Vector3i& f : mesh.faces)
    for (int k = 0; k < 3; ++k) indices.push_back(static_cast<T>(f[k]));
  return Base64Of(indices);
}

// A JavaScript string literal of an object name (names are [a-z0-9_-], escaped all the same).
std::string JsString(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '<') {
      out += "\\u003c";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string MeshScript(const std::string& id, const TriMesh& mesh) {
  static_assert(sizeof(float) == 4, "Float32 positions");
  std::vector<float> positions;
  positions.reserve(mesh.NumVertices() * 3);
  for (const Eigen::Vector3f& p : mesh.vertices)
    positions.insert(positions.end(), {p.x(), p.y(), p.z()});
  const bool small = mesh.NumVertices() <= 65536;
  const std::string indices = small ? IndicesOf<uint16_t>(mesh) : IndicesOf<uint32_t>(mesh);
  std::string quality = "null";
  if (!mesh.quality.empty()) {
    std::vector<uint8_t> q;
    q.reserve(mesh.NumVertices());
    for (size_t i = 0; i < mesh.NumVertices(); ++i) {
      const float v = i < mesh.quality.size() ? mesh.quality[i] : 0.0f;
      const float clamped = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
      q.push_back(static_cast<uint8_t>(std::lround(255 * clamped)));
    }
    quality = "\"" + Base64Of(q) + "\"";
  }
  return "(window.DEFRECON_MESHES = window.DEFRECON_MESHES || {})[" + JsString(id) +
         "] = {vertices: " + std::to_string(mesh.NumVertices()) + ", positions: \"" +
         Base64Of(positions) + "\", indices: \"" + indices +
         "\", index_bytes: " + (small ? "2" : "4") + ", quality: " + quality + "};\n";
}

}  // namespace defrecon
