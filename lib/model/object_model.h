#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "features/features.h"
#include "geometry/mesh.h"
#include "util/json_io.h"

namespace defrecon {

// The object model: what an object of the database is, independent of how it is stored
// (objectdb) or built (objects, meshing, sfm).
enum class ObjectKind { kDevelopable, kNonDevelopable };
std::string ToString(ObjectKind kind);
// Fails naming `where` for anything but "developable" / "non-developable".
ObjectKind ParseObjectKind(const std::string& text, const std::string& where);

// How an object's surface may deform, chosen by its material (schemas/object.schema.json):
// the reconstruction's analytical start and deformation energy follow it (lib/sft).
enum class DeformationKind { kIsometric, kExtensible, kConformal, kRelief, kRigid };
std::string ToString(DeformationKind kind);
// Fails naming `where` and `field` for a name that is not one of the models.
DeformationKind ParseDeformationKind(const std::string& text, const std::string& where,
                                     const std::string& field = "deformation");
// "isometric, extensible, conformal, relief, rigid", for messages and --help.
std::string DeformationKindNames();

struct Deformation {
  DeformationKind kind = DeformationKind::kIsometric;
  // extensible only, required there: the reprojection error in pixels that one unit of
  // relative stretch of an edge weighs as much as (1 / stiffness is the stretch worth 1 px).
  std::optional<double> stiffness;
  // Fails naming `where` when a parameter is missing, out of range, or not the model's.
  void Check(const std::string& where) const;
};
// The fields "deformation" (default isometric) and "stiffness" of an object.json or
// template.json, checked; and written back the same way.
Deformation ReadDeformation(const Json& object, const std::string& where);
void WriteDeformation(const Deformation& d, Json& object);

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
  Deformation deformation;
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
