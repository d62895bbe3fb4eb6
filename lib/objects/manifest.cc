#include "objects/manifest.h"

#include <set>

#include "util/error.h"
#include "util/json_io.h"
#include "util/sha256.h"

namespace defrecon {
namespace {

int CameraParamCount(const std::string& model) {
  if (model == "SIMPLE_PINHOLE") return 3;
  if (model == "PINHOLE") return 4;
  if (model == "SIMPLE_RADIAL") return 4;
  if (model == "RADIAL") return 5;
  if (model == "OPENCV") return 8;
  return -1;
}

std::vector<double> NumberArray(const Json& v, const std::string& where, const std::string& field,
                                size_t count) {
  if (!v.is_array() || (count && v.size() != count))
    Fail(where, field,
         "expected an array of " + (count ? std::to_string(count) + " " : std::string()) +
             "numbers, got " + v.dump());
  std::vector<double> out;
  for (size_t i = 0; i < v.size(); ++i)
    out.push_back(RequireNumber(v[i], where, field + "[" + std::to_string(i) + "]"));
  return out;
}

}  // namespace

bool IsConvexClockwiseQuad(const std::array<Eigen::Vector2d, 4>& q) {
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d a = q[(i + 1) % 4] - q[i];
    const Eigen::Vector2d b = q[(i + 2) % 4] - q[(i + 1) % 4];
    if (a.x() * b.y() - a.y() * b.x() <= 0) return false;
  }
  return true;
}

ObjectManifest ParseManifest(const std::string& text, const std::filesystem::path& file,
                             bool check_files) {
  const std::string where = file.string();
  const Json j = ParseJson(text, where);
  if (!j.is_object()) Fail(where, "", "expected a JSON object");
  static const std::set<std::string> kKnown = {"name",       "kind",      "material", "deformation",
                                               "stiffness",  "notes",     "images",   "size_mm",
                                               "corners_px", "extent_mm", "camera"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!kKnown.count(it.key()))
      Fail(where, it.key(),
           "unknown field (expected name, kind, material, deformation, stiffness, notes, "
           "images, size_mm, corners_px, extent_mm, camera)");
  }
  ObjectManifest m;
  m.file = file;
  m.folder = file.parent_path();
  m.text = text;
  m.name = RequireObjectName(RequireField(j, "name", where), where, "name");
  m.kind = ParseObjectKind(RequireString(RequireField(j, "kind", where), where, "kind"), where);
  m.material = RequireString(RequireField(j, "material", where), where, "material");
  m.deformation = ReadDeformation(j, where);
  if (j.contains("notes")) m.notes = RequireString(j["notes"], where, "notes");

  const Json& images = RequireField(j, "images", where);
  if (!images.is_array() || images.empty())
    Fail(where, "images", "expected a non-empty array of file names");
  for (size_t i = 0; i < images.size(); ++i)
    m.images.push_back(
        RequireRelativePathInside(images[i], where, "images[" + std::to_string(i) + "]"));

  if (m.kind == ObjectKind::kDevelopable) {
    if (m.images.size() != 1)
      Fail(where, "images",
           "a developable object takes exactly one photo, got " + std::to_string(m.images.size()));
    const auto size = NumberArray(RequireField(j, "size_mm", where), where, "size_mm", 2);
    if (!(size[0] > 0 && size[1] > 0 && size[0] <= 1e6 && size[1] <= 1e6))
      Fail(where, "size_mm", "expected [W, H] with 0 < W, H <= 1e6 millimetres");
    m.size_mm = {size[0], size[1]};
    if (j.contains("corners_px")) {
      const Json& c = j["corners_px"];
      if (!c.is_array() || c.size() != 4)
        Fail(where, "corners_px",
             "expected 4 points [[x,y] x4]: top-left, top-right, "
             "bottom-right, bottom-left");
      std::array<Eigen::Vector2d, 4> q;
      for (int i = 0; i < 4; ++i) {
        const auto p = NumberArray(c[i], where, "corners_px[" + std::to_string(i) + "]", 2);
        q[i] = {p[0], p[1]};
      }
      if (!IsConvexClockwiseQuad(q))
        Fail(where, "corners_px",
             "expected a convex quadrilateral in the order top-left, top-right, bottom-right, "
             "bottom-left");
      m.corners_px = q;
    }
    for (const char* f : {"extent_mm", "camera"})
      if (j.contains(f)) Fail(where, f, "only for non-developable objects");
  } else {
    if (m.images.size() < 3)
      Fail(where, "images",
           "a non-developable object needs three or more views, got " +
               std::to_string(m.images.size()));
    m.extent_mm = RequireNumber(RequireField(j, "extent_mm", where), where, "extent_mm");
    if (!(m.extent_mm > 0 && m.extent_mm <= 1e6))
      Fail(where, "extent_mm", "expected a length of 0 to 1e6 millimetres");
    if (j.contains("camera")) {
      const Json& c = j["camera"];
      if (!c.is_object())
        Fail(where, "camera", "expected an object {model, width, height, params}");
      ManifestCamera cam;
      cam.model =
          RequireString(RequireField(c, "model", where + ": camera"), where, "camera.model");
      const int count = CameraParamCount(cam.model);
      if (count < 0)
        Fail(where, "camera.model",
             "expected a COLMAP model (SIMPLE_PINHOLE, PINHOLE, "
             "SIMPLE_RADIAL, RADIAL, OPENCV), got \"" +
                 cam.model + "\"");
      const double width =
          RequireNumber(RequireField(c, "width", where + ": camera"), where, "camera.width");
      const double height =
          RequireNumber(RequireField(c, "height", where + ": camera"), where, "camera.height");
      // Before the casts: a double beyond int's range does not convert.
      if (!(width >= 1 && height >= 1 && width <= 65535 && height <= 65535))
        Fail(where, "camera.width/height", "expected positive pixel sizes up to 65535");
      cam.width = static_cast<int>(width);
      cam.height = static_cast<int>(height);
      cam.params = NumberArray(RequireField(c, "params", where + ": camera"), where,
                               "camera.params", static_cast<size_t>(count));
      m.camera = cam;
    }
    for (const char* f : {"size_mm", "corners_px"})
      if (j.contains(f)) Fail(where, f, "only for developable objects");
  }
  if (check_files) {
    for (size_t i = 0; i < m.images.size(); ++i) {
      const auto p = m.ImagePath(i);
      if (!std::filesystem::is_regular_file(p))
        Fail(where, "images[" + std::to_string(i) + "]", "no such file: " + p.string());
    }
  }
  return m;
}

ObjectManifest ReadManifest(const std::filesystem::path& path) {
  const std::filesystem::path file =
      std::filesystem::is_directory(path) ? path / "object.json" : path;
  if (!std::filesystem::exists(file)) Fail(file.string(), "", "no such manifest");
  return ParseManifest(ReadFile(file), file, true);
}

ObjectRecord MakeObjectRecord(const ObjectManifest& m) {
  ObjectRecord r;
  r.name = m.name;
  r.kind = m.kind;
  r.material = m.material;
  r.deformation = m.deformation;
  r.notes = m.notes;
  r.manifest = m.text;
  if (m.kind == ObjectKind::kDevelopable) {
    r.width_mm = m.size_mm.x();
    r.height_mm = m.size_mm.y();
  } else {
    r.extent_mm = m.extent_mm;
  }
  r.sources.push_back({m.file.filename().string(), Sha256Hex(m.text)});
  for (size_t i = 0; i < m.images.size(); ++i)
    r.sources.push_back({m.images[i], Sha256OfFile(m.ImagePath(i))});
  return r;
}

std::set<std::string> ObjectFolderNames(const std::filesystem::path& objects_dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(objects_dir, ec))
    Fail(objects_dir.string(), "", "not a folder (expected the folder of object folders)");
  std::set<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(objects_dir))
    if (std::filesystem::exists(entry.path() / "object.json"))
      names.insert(entry.path().filename().string());
  return names;
}

std::vector<std::string> ObjectsWithoutFolder(const std::vector<ObjectRecord>& records,
                                              const std::set<std::string>& folders,
                                              const std::filesystem::path& objects_dir) {
  std::vector<std::string> gone;
  for (const ObjectRecord& r : records)
    if (!folders.count(r.name)) gone.push_back(r.name);
  if (folders.empty() && !gone.empty())
    Fail(objects_dir.string(), "",
         "holds no object folder (<name>/object.json); refusing to remove all " +
             std::to_string(gone.size()) + " objects ('objectdb remove NAME' removes one)");
  return gone;
}

}  // namespace defrecon
