#include "results/ground_truth.h"

#include <Eigen/LU>

#include "imageio/image_io.h"
#include "results/camera_json.h"
#include "util/error.h"
#include "util/json_io.h"

namespace defrecon {

namespace {

Json SurfaceToJson(const SurfaceModel& s) {
  Json j = {{"size_mm", {s.size_mm().x(), s.size_mm().y()}}};
  if (s.type() == SurfaceModel::Type::kGeneralisedCylinder) {
    j["type"] = "generalised_cylinder";
    j["direction_deg"] = s.direction_deg();
    j["curvature_per_mm"] = s.curvature_per_mm();
    const PlaneMap& m = s.plane_map();
    if (m.type == PlaneMap::Type::kStretch)
      j["plane_map"] = {{"type", "stretch"},
                        {"scale", {m.scale.x(), m.scale.y()}},
                        {"direction_deg", m.direction_deg}};
    else if (m.type == PlaneMap::Type::kConformal)
      j["plane_map"] = {{"type", "conformal"},
                        {"scale_change", m.scale_change},
                        {"direction_deg", m.direction_deg},
                        {"k_per_mm", {m.k_per_mm.x(), m.k_per_mm.y()}}};
  } else {
    j["type"] = "heightfield";
    j["bumps"] = BumpsToJson(s.bumps());
  }
  return j;
}

// k_per_mm is written for readers of the file; it follows from the size, c and a.
PlaneMap PlaneMapFromJson(const Json& j, const Eigen::Vector2d& size, const std::string& where,
                          const std::string& field) {
  if (!j.is_object()) Fail(where, field, "expected an object");
  const std::string w = where + ": " + field;
  const std::string type = RequireString(RequireField(j, "type", w), where, field + ".type");
  const double dir =
      RequireNumber(RequireField(j, "direction_deg", w), where, field + ".direction_deg");
  if (type == "stretch") {
    const Eigen::Vector2d scale =
        JsonVector(RequireField(j, "scale", w), where, field + ".scale", 2);
    if (!(scale.minCoeff() > 0)) Fail(where, field + ".scale", "expected factors > 0");
    return PlaneMap::Stretch(scale, dir);
  }
  if (type == "conformal") {
    const double c =
        RequireNumber(RequireField(j, "scale_change", w), where, field + ".scale_change");
    if (!(c >= 0 && c < 1)) Fail(where, field + ".scale_change", "expected 0 <= c < 1");
    return PlaneMap::Conformal(size, c, dir);
  }
  Fail(where, field + ".type", "expected \"stretch\" or \"conformal\", got \"" + type + "\"");
}

SurfaceModel SurfaceFromJson(const Json& j, const std::string& where, const std::string& field) {
  if (!j.is_object()) Fail(where, field, "expected an object");
  const Eigen::VectorXd size =
      JsonVector(RequireField(j, "size_mm", where + ": " + field), where, field + ".size_mm", 2);
  if (!(size.minCoeff() > 0)) Fail(where, field + ".size_mm", "expected W, H > 0");
  const std::string type =
      RequireString(RequireField(j, "type", where + ": " + field), where, field + ".type");
  if (type == "generalised_cylinder") {
    const double dir = RequireNumber(RequireField(j, "direction_deg", where + ": " + field), where,
                                     field + ".direction_deg");
    const Eigen::VectorXd c = JsonVector(RequireField(j, "curvature_per_mm", where + ": " + field),
                                         where, field + ".curvature_per_mm", -1);
    return SurfaceModel::Cylinder(
        size, dir, std::vector<double>(c.data(), c.data() + c.size()),
        j.contains("plane_map")
            ? PlaneMapFromJson(j["plane_map"], size, where, field + ".plane_map")
            : PlaneMap());
  }
  if (type == "heightfield") {
    std::vector<GaussianBump> bumps =
        BumpsFromJson(RequireField(j, "bumps", where + ": " + field), where, field + ".bumps");
    return SurfaceModel::Heightfield(size, std::move(bumps));
  }
  Fail(where, field + ".type",
       "expected \"generalised_cylinder\" or \"heightfield\", got \"" + type + "\"");
}

cv::Mat ReadMask(const fs::path& file, int width, int height, const std::string& where,
                 const std::string& field) {
  if (!fs::exists(file)) Fail(where, field, "no such file: " + file.string());
  const cv::Mat m = ReadImage(file, true);
  if (width > 0 && (m.cols != width || m.rows != height))
    Fail(file.string(), "",
         "expected " + std::to_string(width) + "x" + std::to_string(height) + " pixels, got " +
             std::to_string(m.cols) + "x" + std::to_string(m.rows));
  return m;
}

void WritePng(const fs::path& path, const cv::Mat& image) { WriteImage(path, image); }

int VisibilityCols(const GtObject& o) {
  return static_cast<int>(std::ceil(o.surface.size_mm().x() / o.visibility_mm_per_px - 1e-9));
}
int VisibilityRows(const GtObject& o) {
  return static_cast<int>(std::ceil(o.surface.size_mm().y() / o.visibility_mm_per_px - 1e-9));
}

}  // namespace

Json BumpsToJson(const std::vector<GaussianBump>& bumps) {
  Json j = Json::array();
  for (const GaussianBump& b : bumps)
    j.push_back({{"center_mm", {b.center_mm.x(), b.center_mm.y()}},
                 {"height_mm", b.height_mm},
                 {"sigma_mm", b.sigma_mm}});
  return j;
}

std::vector<GaussianBump> BumpsFromJson(const Json& j, const std::string& where,
                                        const std::string& field) {
  if (!j.is_array()) Fail(where, field, "expected an array");
  std::vector<GaussianBump> bumps;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string f = field + "[" + std::to_string(i) + "]";
    GaussianBump b;
    b.center_mm =
        JsonVector(RequireField(j[i], "center_mm", where + ": " + f), where, f + ".center_mm", 2);
    b.height_mm =
        RequireNumber(RequireField(j[i], "height_mm", where + ": " + f), where, f + ".height_mm");
    b.sigma_mm =
        RequireNumber(RequireField(j[i], "sigma_mm", where + ": " + f), where, f + ".sigma_mm");
    if (!(b.sigma_mm > 0)) Fail(where, f + ".sigma_mm", "expected > 0");
    bumps.push_back(b);
  }
  return bumps;
}

const GtObject* GroundTruth::Find(const std::string& name) const {
  for (const GtObject& o : objects)
    if (o.name == name) return &o;
  return nullptr;
}

void WriteGroundTruth(const fs::path& dir, const GroundTruth& gt) {
  Json objects = Json::array();
  for (const GtObject& o : gt.objects) {
    if (o.visibility.rows != VisibilityRows(o) || o.visibility.cols != VisibilityCols(o))
      Fail(dir.string(), o.name, "visibility mask does not cover the template");
    objects.push_back(
        {{"name", o.name},
         {"id", o.id},
         {"kind", o.kind},
         {"in_database", o.in_database},
         {"surface", SurfaceToJson(o.surface)},
         {"pose",
          {{"R", MatrixToJson(o.pose.R)}, {"t_mm", {o.pose.t.x(), o.pose.t.y(), o.pose.t.z()}}}},
         {"visibility", {{"file", o.name + ".visible.png"}, {"mm_per_px", o.visibility_mm_per_px}}},
         {"visible_fraction", o.visible_fraction}});
  }
  const Json j = {{"image", gt.image},
                  {"camera", CameraToJson(gt.camera)},
                  {"mask", "mask.png"},
                  {"objects", objects}};
  ReplaceDirectory(dir, [&](const fs::path& tmp) {
    WriteJsonFile(tmp / kGroundTruthFile, j);
    WritePng(tmp / "mask.png", gt.id_mask);
    for (const GtObject& o : gt.objects) WritePng(tmp / (o.name + ".visible.png"), o.visibility);
  });
}

GroundTruth ReadGroundTruth(const fs::path& dir) {
  const fs::path file = dir / kGroundTruthFile;
  const std::string where = file.string();
  if (!fs::exists(file)) Fail(where, "", "no such file (expected a ground-truth folder)");
  const Json j = ReadJsonFile(file);
  if (!j.is_object()) Fail(where, "", "expected a JSON object");
  GroundTruth gt;
  gt.image = RequireString(RequireField(j, "image", where), where, "image");
  gt.camera = CameraFromJson(RequireField(j, "camera", where), where, "camera");
  const std::string mask = RequireString(RequireField(j, "mask", where), where, "mask");
  gt.id_mask = ReadMask(dir / mask, gt.camera.width, gt.camera.height, where, "mask");
  const Json& objects = RequireField(j, "objects", where);
  if (!objects.is_array()) Fail(where, "objects", "expected an array");
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::string f = "objects[" + std::to_string(i) + "]";
    const Json& oj = objects[i];
    if (!oj.is_object()) Fail(where, f, "expected an object");
    const std::string w = where + ": " + f;
    GtObject o;
    o.name = RequireObjectName(RequireField(oj, "name", w), where, f + ".name");
    if (gt.Find(o.name)) Fail(where, f + ".name", "duplicate object \"" + o.name + "\"");
    o.id = static_cast<int>(RequireInteger(RequireField(oj, "id", w), where, f + ".id", 1, 255));
    o.kind = RequireString(RequireField(oj, "kind", w), where, f + ".kind");
    if (o.kind != "developable" && o.kind != "non-developable")
      Fail(where, f + ".kind", "expected \"developable\" or \"non-developable\"");
    const Json& db = RequireField(oj, "in_database", w);
    if (!db.is_boolean()) Fail(where, f + ".in_database", "expected true or false");
    o.in_database = db.get<bool>();
    o.surface = SurfaceFromJson(RequireField(oj, "surface", w), where, f + ".surface");
    const Json& pose = RequireField(oj, "pose", w);
    o.pose.R = JsonMatrix3(RequireField(pose, "R", w + ".pose"), where, f + ".pose.R");
    if (!(o.pose.R * o.pose.R.transpose()).isIdentity(1e-6) || o.pose.R.determinant() < 0)
      Fail(where, f + ".pose.R", "expected a rotation matrix");
    o.pose.t = JsonVector(RequireField(pose, "t_mm", w + ".pose"), where, f + ".pose.t_mm", 3);
    const Json& vis = RequireField(oj, "visibility", w);
    o.visibility_mm_per_px = RequireNumber(RequireField(vis, "mm_per_px", w + ".visibility"), where,
                                           f + ".visibility.mm_per_px");
    if (!(o.visibility_mm_per_px > 0)) Fail(where, f + ".visibility.mm_per_px", "expected > 0");
    const std::string vf =
        RequireString(RequireField(vis, "file", w + ".visibility"), where, f + ".visibility.file");
    o.visibility =
        ReadMask(dir / vf, VisibilityCols(o), VisibilityRows(o), where, f + ".visibility.file");
    if (oj.contains("visible_fraction"))
      o.visible_fraction = RequireNumber(oj["visible_fraction"], where, f + ".visible_fraction");
    gt.objects.push_back(std::move(o));
  }
  return gt;
}

Eigen::Vector3d TrueSurfacePoint(const GtObject& object, const Eigen::Vector2d& uv) {
  return object.pose.Apply(object.surface.Point(uv));
}

bool IsVisible(const GtObject& object, const Eigen::Vector2d& uv) {
  const int i = static_cast<int>(std::floor(uv.x() / object.visibility_mm_per_px));
  const int j = static_cast<int>(std::floor(uv.y() / object.visibility_mm_per_px));
  if (i < 0 || j < 0 || i >= object.visibility.cols || j >= object.visibility.rows) return false;
  return object.visibility.at<unsigned char>(j, i) > 127;
}

std::optional<Eigen::Vector2d> TrueImagePoint(const GroundTruth& gt, const GtObject& object,
                                              const Eigen::Vector2d& uv) {
  if (!IsVisible(object, uv)) return std::nullopt;
  return Project(gt.camera, TrueSurfacePoint(object, uv));
}

double DistanceToTrueSurface(const GtObject& object, const Eigen::Vector3d& point) {
  const Eigen::Vector3d local = object.pose.R.transpose() * (point - object.pose.t);
  return (object.surface.Point(object.surface.ClosestUv(local)) - local).norm();
}

}  // namespace defrecon
