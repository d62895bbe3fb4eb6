#include "geometry/mesh_io.h"

#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

struct PlyProperty {
  std::string name;
  std::string type;       // scalar type, or the item type of a list
  std::string list_type;  // count type for lists, empty for scalars
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
};

size_t TypeSize(const std::string& t, const std::string& where) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  Fail(where, "header", "unknown PLY type '" + t + "'");
}

double ReadBinary(const char*& p, const std::string& t) {
  double v = 0;
  auto take = [&p](auto x) {
    std::memcpy(&x, p, sizeof(x));
    p += sizeof(x);
    return static_cast<double>(x);
  };
  if (t == "char" || t == "int8")
    v = take(int8_t{});
  else if (t == "uchar" || t == "uint8")
    v = take(uint8_t{});
  else if (t == "short" || t == "int16")
    v = take(int16_t{});
  else if (t == "ushort" || t == "uint16")
    v = take(uint16_t{});
  else if (t == "int" || t == "int32")
    v = take(int32_t{});
  else if (t == "uint" || t == "uint32")
    v = take(uint32_t{});
  else if (t == "float" || t == "float32")
    v = take(float{});
  else
    v = take(double{});
  return v;
}

}  // namespace

void WritePly(const std::filesystem::path& path, const TriMesh& mesh) {
  std::ostringstream out;
  out << "ply\nformat ascii 1.0\ncomment defrecon mesh: camera frame mm (x right, y down, "
         "z forward), u v template parameterization\n";
  out << "element vertex " << mesh.vertices.size() << "\n";
  out << "property float x\nproperty float y\nproperty float z\n";
  out << "property float u\nproperty float v\n";
  const bool quality = !mesh.quality.empty();
  if (quality) out << "property float quality\n";
  out << "element face " << mesh.faces.size() << "\n";
  out << "property list uchar int vertex_indices\nend_header\n";
  out.precision(9);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& p = mesh.vertices[i];
    const Eigen::Vector2f uv = i < mesh.uv.size() ? mesh.uv[i] : Eigen::Vector2f::Zero();
    out << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << uv.x() << ' ' << uv.y();
    if (quality) out << ' ' << (i < mesh.quality.size() ? mesh.quality[i] : 0.0f);
    out << '\n';
  }
  for (const auto& f : mesh.faces) out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
  WriteFileAtomic(path, out.str());
}

TriMesh ReadPly(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string data = ReadFile(path);
  size_t header_end = data.find("end_header");
  if (data.compare(0, 3, "ply") != 0 || header_end == std::string::npos)
    Fail(where, "", "not a PLY file (expected 'ply' ... 'end_header')");
  header_end = data.find('\n', header_end);
  if (header_end == std::string::npos) Fail(where, "header", "truncated");
  std::istringstream header(data.substr(0, header_end));
  std::string line, format;
  std::vector<PlyElement> elements;
  while (std::getline(header, line)) {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format") {
      ls >> format;
    } else if (word == "element") {
      PlyElement e;
      ls >> e.name >> e.count;
      // Each item takes a byte at least: a larger count is a corrupt header (and "-1" reads
      // as 2^64 - 1).
      if (e.count > data.size())
        Fail(where, "element " + e.name,
             "count " + std::to_string(e.count) + " exceeds the file's " +
                 std::to_string(data.size()) + " bytes");
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) Fail(where, "header", "property before any element");
      PlyProperty p;
      ls >> p.type;
      if (p.type == "list") {
        p.list_type = p.type;
        ls >> p.list_type >> p.type;
      }
      ls >> p.name;
      elements.back().properties.push_back(p);
    }
  }
  if (format != "ascii" && format != "binary_little_endian")
    Fail(where, "format", "expected ascii or binary_little_endian, got '" + format + "'");
  TriMesh mesh;
  const bool ascii = format == "ascii";
  std::istringstream text(ascii ? data.substr(header_end + 1) : std::string());
  const char* p = data.data() + header_end + 1;
  const char* end = data.data() + data.size();
  auto next = [&](const std::string& type) -> double {
    if (ascii) {
      double v;
      if (!(text >> v)) Fail(where, "body", "truncated or non-numeric data");
      return v;
    }
    if (p + TypeSize(type, where) > end) Fail(where, "body", "truncated binary data");
    return ReadBinary(p, type);
  };
  for (const PlyElement& e : elements) {
    for (size_t i = 0; i < e.count; ++i) {
      Eigen::Vector3f xyz = Eigen::Vector3f::Zero();
      Eigen::Vector2f uv = Eigen::Vector2f::Zero();
      float quality = 0;
      bool has_quality = false;
      for (const PlyProperty& prop : e.properties) {
        if (!prop.list_type.empty()) {
          // Counts and indices are checked before they become sizes and ints.
          const double count = next(prop.list_type);
          if (!(count >= 0 && count <= static_cast<double>(data.size())))
            Fail(where, e.name + "." + prop.name,
                 "list of " + std::to_string(count) + " items, more than the file holds");
          const bool face =
              e.name == "face" && (prop.name == "vertex_indices" || prop.name == "vertex_index");
          std::vector<int> idx;
          for (size_t k = 0; k < static_cast<size_t>(count); ++k) {
            const double index = next(prop.type);
            if (!face) continue;
            if (!(index >= 0 && index < static_cast<double>(std::numeric_limits<int>::max())))
              Fail(where, "face", "vertex index out of range");
            idx.push_back(static_cast<int>(index));
          }
          for (size_t k = 1; k + 1 < idx.size(); ++k)
            mesh.faces.emplace_back(idx[0], idx[k], idx[k + 1]);
          continue;
        }
        const double v = next(prop.type);
        if (e.name != "vertex") continue;
        // A coordinate that a float cannot hold, or NaN, would poison every figure after.
        if (!(std::abs(v) <= 1e30))
          Fail(where, "vertex[" + std::to_string(i) + "]." + prop.name,
               "is " + std::to_string(v) + ", expected a finite coordinate");
        if (prop.name == "x") xyz.x() = static_cast<float>(v);
        if (prop.name == "y") xyz.y() = static_cast<float>(v);
        if (prop.name == "z") xyz.z() = static_cast<float>(v);
        if (prop.name == "u" || prop.name == "s") uv.x() = static_cast<float>(v);
        if (prop.name == "v" || prop.name == "t") uv.y() = static_cast<float>(v);
        if (prop.name == "quality") {
          quality = static_cast<float>(v);
          has_quality = true;
        }
      }
      if (e.name == "vertex") {
        mesh.vertices.push_back(xyz);
        mesh.uv.push_back(uv);
        if (has_quality) mesh.quality.push_back(quality);
      }
    }
  }
  for (const auto& f : mesh.faces) {
    if (f.minCoeff() < 0 || f.maxCoeff() >= static_cast<int>(mesh.vertices.size()))
      Fail(where, "face", "vertex index out of range");
  }
  return mesh;
}

void WriteObj(const std::filesystem::path& path, const TriMesh& mesh, double uv_width,
              double uv_height, const std::string& texture_file) {
  const std::string mtl_name = path.stem().string() + ".mtl";
  std::ostringstream out;
  out.precision(9);
  out << "# defrecon template mesh (millimetres)\n";
  if (!texture_file.empty()) out << "mtllib " << mtl_name << "\nusemtl texture\n";
  for (const auto& v : mesh.vertices) out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& t : mesh.uv) {
    // OBJ texture space has v up, our template has v down.
    out << "vt " << t.x() / uv_width << ' ' << 1.0 - t.y() / uv_height << '\n';
  }
  for (const auto& f : mesh.faces) {
    out << 'f';
    for (int k = 0; k < 3; ++k) out << ' ' << f[k] + 1 << '/' << f[k] + 1;
    out << '\n';
  }
  if (!texture_file.empty()) {
    WriteFileAtomic(path.parent_path() / mtl_name,
                    "newmtl texture\nKa 1 1 1\nKd 1 1 1\nmap_Kd " + texture_file + "\n");
  }
  WriteFileAtomic(path, out.str());
}

}  // namespace defrecon
