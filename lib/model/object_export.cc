#include "model/object_export.h"

#include <cstdio>

#include "geometry/mesh_io.h"
#include "util/files.h"

namespace defrecon {

namespace {

// "210x297 mm", "extent 300 mm", or "-" without a size.
std::string SizeText(const ObjectRecord& r) {
  char buffer[64];
  if (r.width_mm && r.height_mm) {
    std::snprintf(buffer, sizeof(buffer), "%gx%g mm", *r.width_mm, *r.height_mm);
  } else if (r.extent_mm) {
    std::snprintf(buffer, sizeof(buffer), "extent %g mm", *r.extent_mm);
  } else {
    return "-";
  }
  return buffer;
}

std::string ListLine(const std::string& name, const std::string& kind, const std::string& material,
                     const std::string& model, const std::string& size, const std::string& features,
                     const std::string& vertices, const std::string& created) {
  const auto print = [&](char* out, size_t room) {
    return std::snprintf(out, room, "%-24s %-16s %-12s %-16s %-18s %9s %9s  %s", name.c_str(),
                         kind.c_str(), material.c_str(), model.c_str(), size.c_str(),
                         features.c_str(), vertices.c_str(), created.c_str());
  };
  std::string line(static_cast<size_t>(print(nullptr, 0)), '\0');
  print(&line[0], line.size() + 1);
  return line;
}

}  // namespace

void WriteTexturedObj(const std::filesystem::path& dir, const std::string& name,
                      const TriMesh& mesh, const ObjectRecord& record,
                      const std::optional<ObjectTexture>& texture) {
  std::string texture_file;
  double uw = record.width_mm.value_or(1), vh = record.height_mm.value_or(1);
  if (texture) {
    texture_file = name + "_texture." + texture->format;
    WriteFileAtomic(dir / texture_file, std::string(texture->data.begin(), texture->data.end()));
    if (!record.width_mm) {
      uw = texture->width / texture->px_per_mm;
      vh = texture->height / texture->px_per_mm;
    }
  }
  WriteObj(dir / (name + ".obj"), mesh, uw, vh, texture_file);
}

Json ObjectJson(const ObjectRecord& r, size_t features, const TriMesh& m) {
  Json j = {{"name", r.name},
            {"kind", ToString(r.kind)},
            {"material", r.material},
            {"notes", r.notes},
            {"created_at", r.created_at},
            {"features", features},
            {"vertices", m.NumVertices()},
            {"faces", m.NumFaces()}};
  WriteDeformation(r.deformation, j);
  if (r.width_mm) j["size_mm"] = {*r.width_mm, *r.height_mm};
  if (r.extent_mm) j["extent_mm"] = *r.extent_mm;
  Json sources = Json::array();
  for (const auto& s : r.sources) sources.push_back({{"path", s.path}, {"sha256", s.sha256}});
  j["sources"] = sources;
  return j;
}

Json ObjectEntryJson(const ObjectEntry& e) {
  Json j = ObjectJson(e.record, e.features.size(), e.mesh);
  j["manifest"] = Json::parse(e.record.manifest, nullptr, false);
  if (e.texture)
    j["texture"] = {{"format", e.texture->format},
                    {"width", e.texture->width},
                    {"height", e.texture->height},
                    {"px_per_mm", e.texture->px_per_mm}};
  j["face_metric"] = e.face_metric.empty() ? "identity" : "per face";
  return j;
}

std::string ObjectListHeader() {
  return ListLine("NAME", "KIND", "MATERIAL", "DEFORMATION", "SIZE", "FEATURES", "VERTICES",
                  "CREATED");
}

std::string ObjectListLine(const ObjectRecord& r, size_t features, size_t vertices) {
  std::string model = ToString(r.deformation.kind);
  if (r.deformation.stiffness) {
    char k[32];
    std::snprintf(k, sizeof(k), " k=%g", *r.deformation.stiffness);
    model += k;
  }
  return ListLine(r.name, ToString(r.kind), r.material, model, SizeText(r),
                  std::to_string(features), std::to_string(vertices), r.created_at);
}

}  // namespace defrecon
