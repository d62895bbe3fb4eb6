#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "features/features.h"
#include "geometry/mesh.h"

namespace defrecon {

// The object model: what an object of the database is, independent of how it is stored
// (objectdb) or built (objects, meshing, sfm).
enum class ObjectKind { kDevelopable, kNonDevelopable };
std::string ToString(ObjectKind kind);
// Fails naming `where` for anything but "developable" / "non-developable".
ObjectKind ParseObjectKind(const std::string& text, const std::string& where);

struct SourceFile {
  std::string path;  // as given in the manifest, relative to the object folder
  std::string sha256;
};

// The descriptive row of an object.
struct ObjectRecord {
  int64_t id = 0;
  std::string name;
  ObjectKind kind = ObjectKind::kDevelopable;
  std::string material;
  std::string deformation = "isometric";
  std::optional<double> stiffness;
  std::optional<double> width_mm, height_mm;  // developable
  std::optional<double> extent_mm;            // non-developable
  std::string notes;
  std::string manifest;    // object.json text
  std::string created_at;  // ISO 8601 UTC, set by PutObject when empty
  std::vector<SourceFile> sources;
};

// Features in template terms: keypoint x, y are parameterization (P) coordinates.
struct ObjectFeatures {
  std::vector<Keypoint> keypoints;
  Descriptors descriptors;
  std::vector<Eigen::Vector3f> points;  // on the template T
  std::vector<SurfacePoint> locations;  // face + barycentric on the mesh
  size_t size() const { return keypoints.size(); }
};

struct ObjectTexture {
  std::string format;  // "png" | "jpg"
  int width = 0, height = 0;
  double px_per_mm = 1.0;
  std::vector<unsigned char> data;  // encoded image file
};

// Everything the database holds about one object.
struct ObjectEntry {
  ObjectRecord record;
  ObjectFeatures features;
  TriMesh mesh;                              // T (vertices) and P (uv)
  std::vector<Eigen::Vector3f> face_metric;  // per face g11 g12 g22; empty: G = I
  std::optional<ObjectTexture> texture;
};

// The current UTC time as ISO 8601 ("2026-12-14T00:22:32Z").
std::string UtcTimestamp();

}  // namespace defrecon
