#include "synthesis/scene.h"

#include <Eigen/Dense>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <regex>

#include "geometry/mesh.h"
#include "imageio/image_io.h"
#include "model/object_model.h"
#include "results/camera_json.h"
#include "results/evaluation.h"
#include "results/ground_truth.h"
#include "results/result_file.h"
#include "synthesis/renderer.h"
#include "util/error.h"
#include "util/json_io.h"

namespace defrecon {

namespace {

constexpr double kPi = 3.14159265358979323846;

// A stable string hash (std::hash may differ between library versions) for per-item seeds.
uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

// Field readers with defaults: a present field must have the right type.
double NumberOr(const Json& j, const char* key, double fallback, const std::string& where,
                const std::string& field) {
  if (!j.contains(key)) return fallback;
  return RequireNumber(j[key], where, field + "." + key);
}
std::string StringOr(const Json& j, const char* key, const std::string& fallback,
                     const std::string& where, const std::string& field) {
  if (!j.contains(key)) return fallback;
  return RequireString(j[key], where, field + "." + key);
}
Eigen::Vector3d Vector3Or(const Json& j, const char* key, const Eigen::Vector3d& fallback,
                          const std::string& where, const std::string& field) {
  if (!j.contains(key)) return fallback;
  return JsonVector(j[key], where, field + "." + key, 3);
}
void CheckKeys(const Json& j, const std::vector<std::string>& allowed, const std::string& where,
               const std::string& field) {
  if (!j.is_object()) Fail(where, field, "expected an object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end())
      Fail(where, field.empty() ? it.key() : field + "." + it.key(), "unknown field");
}

std::vector<GaussianBump> ParseBumps(const Json& bj, const std::string& where,
                                     const std::string& f) {
  if (!bj.is_array() || bj.empty()) Fail(where, f, "expected a non-empty array");
  for (size_t i = 0; i < bj.size(); ++i)
    CheckKeys(bj[i], {"center_mm", "height_mm", "sigma_mm"}, where,
              f + "[" + std::to_string(i) + "]");
  return BumpsFromJson(bj, where, f);
}

SceneObject ParseObject(const Json& j, const std::string& where, const std::string& f) {
  CheckKeys(j,
            {"name", "kind", "material", "deformation", "stiffness", "in_database", "texture",
             "texture_contrast", "size_mm", "bumps", "sheet_photo", "views"},
            where, f);
  SceneObject o;
  o.name = RequireObjectName(RequireField(j, "name", where + ": " + f), where, f + ".name");
  o.kind = RequireString(RequireField(j, "kind", where + ": " + f), where, f + ".kind");
  if (o.kind != "developable" && o.kind != "non-developable")
    Fail(where, f + ".kind", "expected \"developable\" or \"non-developable\"");
  o.material = StringOr(j, "material", o.kind == "developable" ? "paper" : "cloth", where, f);
  o.deformation = StringOr(j, "deformation", "", where, f);
  if (!o.deformation.empty()) ParseDeformationKind(o.deformation, where, f + ".deformation");
  if (j.contains("stiffness")) {
    o.stiffness = RequireNumber(j["stiffness"], where, f + ".stiffness");
    if (!(*o.stiffness >= 0)) Fail(where, f + ".stiffness", "expected >= 0");
  }
  if (j.contains("in_database")) {
    if (!j["in_database"].is_boolean()) Fail(where, f + ".in_database", "expected true or false");
    o.in_database = j["in_database"].get<bool>();
  }
  o.texture = RequireString(RequireField(j, "texture", where + ": " + f), where, f + ".texture");
  o.texture_contrast = NumberOr(j, "texture_contrast", 1.0, where, f);
  if (!(o.texture_contrast > 0 && o.texture_contrast <= 1))
    Fail(where, f + ".texture_contrast", "expected 0 < texture_contrast <= 1");
  o.size_mm = JsonVector(RequireField(j, "size_mm", where + ": " + f), where, f + ".size_mm", 2);
  if (!(o.size_mm.minCoeff() > 0)) Fail(where, f + ".size_mm", "expected W, H > 0 mm");
  if (o.kind == "non-developable") {
    o.bumps = ParseBumps(RequireField(j, "bumps", where + ": " + f), where, f + ".bumps");
    if (j.contains("views")) {
      const Json& v = j["views"];
      const std::string vf = f + ".views";
      CheckKeys(
          v, {"count", "width", "height", "fx", "elevation_deg", "distance_mm", "background_grey"},
          where, vf);
      o.views.count = static_cast<int>(NumberOr(v, "count", o.views.count, where, vf));
      o.views.width = static_cast<int>(NumberOr(v, "width", o.views.width, where, vf));
      o.views.height = static_cast<int>(NumberOr(v, "height", o.views.height, where, vf));
      o.views.fx = NumberOr(v, "fx", o.views.fx, where, vf);
      o.views.elevation_deg = NumberOr(v, "elevation_deg", o.views.elevation_deg, where, vf);
      o.views.distance_mm = NumberOr(v, "distance_mm", o.views.distance_mm, where, vf);
      o.views.background_grey = NumberOr(v, "background_grey", o.views.background_grey, where, vf);
    }
    if (o.views.count < 3) Fail(where, f + ".views.count", "expected 3 or more views");
    if (o.views.width < 16 || o.views.height < 16 || !(o.views.fx > 0))
      Fail(where, f + ".views", "expected width, height >= 16 and fx > 0");
  } else if (j.contains("sheet_photo")) {
    const Json& p = j["sheet_photo"];
    const std::string pf = f + ".sheet_photo";
    CheckKeys(p, {"angled", "width", "height", "rotation_deg", "background"}, where, pf);
    if (p.contains("angled")) {
      if (!p["angled"].is_boolean()) Fail(where, pf + ".angled", "expected true or false");
      o.sheet_photo.angled = p["angled"].get<bool>();
    }
    o.sheet_photo.width = static_cast<int>(NumberOr(p, "width", o.sheet_photo.width, where, pf));
    o.sheet_photo.height = static_cast<int>(NumberOr(p, "height", o.sheet_photo.height, where, pf));
    o.sheet_photo.rotation_deg =
        Vector3Or(p, "rotation_deg", o.sheet_photo.rotation_deg, where, pf);
    o.sheet_photo.background = StringOr(p, "background", "", where, pf);
    if (o.sheet_photo.width < 16 || o.sheet_photo.height < 16)
      Fail(where, pf + ".width/height", "expected >= 16 pixels");
  }
  return o;
}

SceneInstance ParseInstance(const Json& j, const std::string& where, const std::string& f) {
  CheckKeys(
      j,
      {"object", "rotation_deg", "center_px", "depth_mm", "bend", "stretch", "conformal", "bumps"},
      where, f);
  SceneInstance s;
  s.object = RequireString(RequireField(j, "object", where + ": " + f), where, f + ".object");
  s.rotation_deg = Vector3Or(j, "rotation_deg", s.rotation_deg, where, f);
  s.center_px =
      JsonVector(RequireField(j, "center_px", where + ": " + f), where, f + ".center_px", 2);
  s.depth_mm = RequireNumber(RequireField(j, "depth_mm", where + ": " + f), where, f + ".depth_mm");
  if (!(s.depth_mm > 0)) Fail(where, f + ".depth_mm", "expected > 0");
  if (j.contains("bend")) {
    const Json& b = j["bend"];
    CheckKeys(b, {"direction_deg", "curvature_per_mm"}, where, f + ".bend");
    s.bend_direction_deg = NumberOr(b, "direction_deg", 0, where, f + ".bend");
    const Eigen::VectorXd c = JsonVector(RequireField(b, "curvature_per_mm", where + ": " + f),
                                         where, f + ".bend.curvature_per_mm", -1);
    s.curvature_per_mm.assign(c.data(), c.data() + c.size());
  }
  // Factors in 0.5..2 already exceed real materials' stretch: the range only catches typos.
  if (j.contains("stretch")) {
    const Json& st = j["stretch"];
    const std::string sf = f + ".stretch";
    CheckKeys(st, {"scale", "direction_deg"}, where, sf);
    s.stretch_scale =
        JsonVector(RequireField(st, "scale", where + ": " + sf), where, sf + ".scale", 2);
    if (!(s.stretch_scale->minCoeff() >= 0.5 && s.stretch_scale->maxCoeff() <= 2))
      Fail(where, sf + ".scale", "expected factors in [0.5, 2]");
    s.stretch_direction_deg = NumberOr(st, "direction_deg", 0, where, sf);
  }
  if (j.contains("conformal")) {
    const Json& cj = j["conformal"];
    const std::string cf = f + ".conformal";
    if (j.contains("stretch")) Fail(where, cf, "give either stretch or conformal, not both");
    CheckKeys(cj, {"scale_change", "direction_deg"}, where, cf);
    s.conformal_scale_change = RequireNumber(RequireField(cj, "scale_change", where + ": " + cf),
                                             where, cf + ".scale_change");
    if (!(*s.conformal_scale_change >= 0 && *s.conformal_scale_change <= 0.5))
      Fail(where, cf + ".scale_change", "expected 0 <= c <= 0.5");
    if (cj.contains("direction_deg"))
      s.conformal_direction_deg = RequireNumber(cj["direction_deg"], where, cf + ".direction_deg");
  }
  if (j.contains("bumps")) s.bumps = ParseBumps(j["bumps"], where, f + ".bumps");
  return s;
}

ScenePhoto ParsePhoto(const Json& j, const std::string& where, const std::string& f) {
  CheckKeys(j,
            {"stem", "width", "height", "fx", "fy", "cx", "cy", "background", "instances", "gain",
             "bias", "noise_sigma", "jpeg_quality", "supersampling", "ambient", "light_direction"},
            where, f);
  ScenePhoto p;
  p.stem = RequireString(RequireField(j, "stem", where + ": " + f), where, f + ".stem");
  if (!std::regex_match(p.stem, std::regex("[A-Za-z0-9_.-]+")))
    Fail(where, f + ".stem", "expected a file stem of [A-Za-z0-9_.-]");
  p.width = static_cast<int>(NumberOr(j, "width", p.width, where, f));
  p.height = static_cast<int>(NumberOr(j, "height", p.height, where, f));
  if (p.width < 16 || p.height < 16) Fail(where, f + ".width/height", "expected >= 16 pixels");
  p.fx = NumberOr(j, "fx", p.fx, where, f);
  p.fy = NumberOr(j, "fy", p.fx, where, f);
  if (!(p.fx > 0 && p.fy > 0)) Fail(where, f + ".fx/fy", "expected > 0");
  p.cx = NumberOr(j, "cx", 0.5 * p.width, where, f);
  p.cy = NumberOr(j, "cy", 0.5 * p.height, where, f);
  p.background = StringOr(j, "background", "", where, f);
  if (j.contains("instances")) {
    const Json& ij = j["instances"];
    if (!ij.is_array()) Fail(where, f + ".instances", "expected an array");
    for (size_t i = 0; i < ij.size(); ++i)
      p.instances.push_back(
          ParseInstance(ij[i], where, f + ".instances[" + std::to_string(i) + "]"));
  }
  p.gain = NumberOr(j, "gain", p.gain, where, f);
  p.bias = NumberOr(j, "bias", p.bias, where, f);
  p.noise_sigma = NumberOr(j, "noise_sigma", p.noise_sigma, where, f);
  if (p.noise_sigma < 0) Fail(where, f + ".noise_sigma", "expected >= 0");
  p.jpeg_quality = static_cast<int>(NumberOr(j, "jpeg_quality", p.jpeg_quality, where, f));
  if (p.jpeg_quality < 0 || p.jpeg_quality > 100)
    Fail(where, f + ".jpeg_quality", "expected 0 (PNG) or 1..100");
  p.supersampling = static_cast<int>(NumberOr(j, "supersampling", p.supersampling, where, f));
  if (p.supersampling < 1 || p.supersampling > 8)
    Fail(where, f + ".supersampling", "expected 1..8");
  p.ambient = NumberOr(j, "ambient", p.ambient, where, f);
  if (p.ambient < 0 || p.ambient > 1) Fail(where, f + ".ambient", "expected 0..1");
  p.light_direction = Vector3Or(j, "light_direction", p.light_direction, where, f);
  if (!(p.light_direction.norm() > 0)) Fail(where, f + ".light_direction", "expected non-zero");
  return p;
}

cv::Mat LoadTexture(const fs::path& path, const std::string& where, const std::string& field) {
  if (!fs::exists(path)) Fail(where, field, "no such file: " + path.string());
  return ToFloatBgr(ReadImage(path, false));
}

// An object's texture, its contrast scaled about its mean colour (a low-texture object).
cv::Mat SceneObjectTexture(const SceneSpec& spec, const SceneObject& object) {
  cv::Mat texture = LoadTexture(spec.Resolve(object.texture.string()), spec.file.string(),
                                "objects." + object.name + ".texture");
  if (object.texture_contrast < 1) {
    const cv::Scalar mean = cv::mean(texture);
    texture = (texture - mean) * object.texture_contrast + mean;
  }
  return texture;
}

// The background photo scaled to cover the frame and centre-cropped, or plain grey.
cv::Mat LoadBackground(const SceneSpec& spec, const std::string& file, int width, int height,
                       double grey, const std::string& field) {
  if (file.empty()) return cv::Mat(height, width, CV_32FC3, cv::Scalar::all(grey));
  const cv::Mat image = LoadTexture(spec.Resolve(file), spec.file.string(), field);
  const double scale =
      std::max(static_cast<double>(width) / image.cols, static_cast<double>(height) / image.rows);
  cv::Mat scaled;
  cv::resize(image, scaled, cv::Size(), scale, scale, scale < 1 ? cv::INTER_AREA : cv::INTER_CUBIC);
  const int x0 = (scaled.cols - width) / 2, y0 = (scaled.rows - height) / 2;
  return scaled(cv::Rect(std::max(0, x0), std::max(0, y0), width, height)).clone();
}

// JPEG at `jpeg_quality`, or PNG when it is 0.
void WriteRendered(const fs::path& path, const cv::Mat& image, int jpeg_quality) {
  const std::vector<unsigned char> bytes =
      EncodeImage(image, jpeg_quality > 0 ? ImageFormat::kJpeg : ImageFormat::kPng, jpeg_quality);
  WriteFileAtomic(path, std::string(bytes.begin(), bytes.end()));
}

Camera MakeCamera(int width, int height, double fx, double fy, double cx, double cy,
                  const std::string& source) {
  Camera c;
  c.width = width;
  c.height = height;
  c.K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  c.distortion.assign(5, 0.0);
  c.source = source;
  return c;
}

// A camera at `center` (object frame) looking at the object's origin, image y towards the
// object's +z (its underside): the pose taking object points to that camera's frame.
RigidPose LookAt(const Eigen::Vector3d& center) {
  const Eigen::Vector3d forward = (-center).normalized();
  const Eigen::Vector3d right = Eigen::Vector3d::UnitZ().cross(forward).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  RigidPose pose;
  pose.R.row(0) = right.transpose();
  pose.R.row(1) = down.transpose();
  pose.R.row(2) = forward.transpose();
  pose.t = -pose.R * center;
  return pose;
}

}  // namespace

Camera PhotoCamera(const ScenePhoto& p) {
  return MakeCamera(p.width, p.height, p.fx, p.fy, p.cx, p.cy, "synth-scene");
}

void WritePhotoCameras(const SceneSpec& spec, const fs::path& images_dir) {
  bool shared = true;
  for (const ScenePhoto& p : spec.photos)
    shared = shared && PhotoCamera(p).K == PhotoCamera(spec.photos[0]).K &&
             p.width == spec.photos[0].width && p.height == spec.photos[0].height;
  fs::create_directories(images_dir);
  if (shared && !spec.photos.empty()) {
    WriteOpenCvCamera(images_dir / "camera.yml", PhotoCamera(spec.photos[0]));
    return;
  }
  for (const ScenePhoto& p : spec.photos)
    WriteOpenCvCamera(images_dir / (p.stem + ".camera.yml"), PhotoCamera(p));
}

const SceneObject* SceneSpec::Find(const std::string& name) const {
  for (const SceneObject& o : objects)
    if (o.name == name) return &o;
  return nullptr;
}

fs::path SceneSpec::Resolve(const std::string& relative) const {
  const fs::path p(relative);
  return p.is_absolute() ? p : file.parent_path() / p;
}

SceneSpec ReadSceneSpec(const fs::path& path) {
  const std::string where = path.string();
  if (!fs::exists(path)) Fail(where, "", "no such file");
  const Json j = ReadJsonFile(path);
  CheckKeys(j, {"seed", "objects", "photos", "notes"}, where, "");
  SceneSpec spec;
  spec.file = path;
  spec.seed = static_cast<uint64_t>(NumberOr(j, "seed", 1, where, "spec"));
  const Json& objects = RequireField(j, "objects", where);
  if (!objects.is_array()) Fail(where, "objects", "expected an array");
  for (size_t i = 0; i < objects.size(); ++i) {
    SceneObject o = ParseObject(objects[i], where, "objects[" + std::to_string(i) + "]");
    if (spec.Find(o.name)) Fail(where, "objects[" + std::to_string(i) + "].name", "duplicate");
    spec.objects.push_back(std::move(o));
  }
  if (j.contains("photos")) {
    const Json& photos = j["photos"];
    if (!photos.is_array()) Fail(where, "photos", "expected an array");
    for (size_t i = 0; i < photos.size(); ++i) {
      const std::string f = "photos[" + std::to_string(i) + "]";
      ScenePhoto p = ParsePhoto(photos[i], where, f);
      for (size_t k = 0; k < p.instances.size(); ++k) {
        const std::string inf = f + ".instances[" + std::to_string(k) + "].object";
        if (!spec.Find(p.instances[k].object))
          Fail(where, inf, "no object \"" + p.instances[k].object + "\" in objects");
        for (size_t m = 0; m < k; ++m)
          if (p.instances[m].object == p.instances[k].object)
            Fail(where, inf, "an object appears at most once per photo");
        if (!p.instances[k].bumps.empty() &&
            spec.Find(p.instances[k].object)->kind != "non-developable")
          Fail(where, f + ".instances[" + std::to_string(k) + "].bumps",
               "only a non-developable object's heightfield can be deformed");
        // A heightfield deforms through its bumps; a plane map under it would also have to
        // carry its heights and normals along.
        if ((p.instances[k].stretch_scale || p.instances[k].conformal_scale_change) &&
            spec.Find(p.instances[k].object)->kind != "developable")
          Fail(where,
               f + ".instances[" + std::to_string(k) + "]." +
                   (p.instances[k].stretch_scale ? "stretch" : "conformal"),
               "only a developable sheet's plane can be stretched or mapped; deform a "
               "heightfield with bumps");
      }
      if (p.instances.size() > 254) Fail(where, f + ".instances", "at most 254 objects");
      for (const ScenePhoto& q : spec.photos)
        if (q.stem == p.stem) Fail(where, f + ".stem", "duplicate stem \"" + p.stem + "\"");
      spec.photos.push_back(std::move(p));
    }
  }
  return spec;
}

SurfaceModel InstanceSurface(const SceneObject& object, const SceneInstance& instance) {
  if (object.kind == "non-developable")
    return SurfaceModel::Heightfield(object.size_mm,
                                     instance.bumps.empty() ? object.bumps : instance.bumps);
  PlaneMap map;
  if (instance.stretch_scale)
    map = PlaneMap::Stretch(*instance.stretch_scale, instance.stretch_direction_deg);
  else if (instance.conformal_scale_change)
    map =
        PlaneMap::Conformal(object.size_mm, *instance.conformal_scale_change,
                            instance.conformal_direction_deg.value_or(
                                std::atan2(object.size_mm.y(), object.size_mm.x()) * 180.0 / kPi));
  return SurfaceModel::Cylinder(object.size_mm, instance.bend_direction_deg,
                                instance.curvature_per_mm, map);
}

std::vector<Eigen::Vector3d> ViewRingCentres(const ViewRingSpec& v, double extent_mm) {
  const double distance =
      v.distance_mm > 0 ? v.distance_mm : v.fx * extent_mm / (0.8 * std::min(v.width, v.height));
  std::vector<Eigen::Vector3d> centres;
  for (int i = 0; i < v.count; ++i) {
    const double azimuth = 2 * kPi * i / v.count;
    const double elevation = (v.elevation_deg + (i % 2 ? 15.0 : 0.0)) * kPi / 180.0;
    // Above the object is its front side, local -z.
    centres.push_back(distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                 std::cos(elevation) * std::sin(azimuth),
                                                 -std::sin(elevation)));
  }
  return centres;
}

double PrincipalExtentMm(const SurfaceModel& surface) {
  constexpr int kGrid = 100;
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i <= kGrid; ++i)
    for (int j = 0; j <= kGrid; ++j) {
      points.push_back(
          surface.Point({surface.size_mm().x() * i / kGrid, surface.size_mm().y() * j / kGrid}));
      mean += points.back();
    }
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  double extent = 0;
  for (int a = 0; a < 3; ++a) {
    double lo = 1e300, hi = -1e300;
    for (const auto& p : points) {
      const double x = eig.eigenvectors().col(a).dot(p);
      lo = std::min(lo, x), hi = std::max(hi, x);
    }
    extent = std::max(extent, hi - lo);
  }
  return extent;
}

void WriteObjectFolder(const SceneSpec& spec, const SceneObject& object,
                       const fs::path& objects_dir) {
  const std::string where = spec.file.string();
  const cv::Mat texture = SceneObjectTexture(spec, object);
  const uint64_t seed = spec.seed * 1000003ull + Fnv1a(object.name);
  Json manifest = {{"name", object.name}, {"kind", object.kind}, {"material", object.material}};
  if (!object.deformation.empty()) manifest["deformation"] = object.deformation;
  if (object.stiffness) manifest["stiffness"] = *object.stiffness;
  ReplaceDirectory(objects_dir / object.name, [&](const fs::path& tmp) {
    RenderOptions ro;
    ro.supersampling = 3;
    if (object.kind == "developable") {
      const SurfaceModel flat = SurfaceModel::Flat(object.size_mm);
      const SheetPhotoSpec& sp = object.sheet_photo;
      RenderItem item{&flat, {}, texture, {}, 1};
      Camera camera;
      cv::Mat background;
      std::string file = object.name + ".jpg";
      if (!sp.angled) {
        // The sheet fills the photo edge to edge: corners on the outer pixel edges.
        const int w = sp.width;
        const int h = std::max(
            16, static_cast<int>(std::lround(w * object.size_mm.y() / object.size_mm.x())));
        const double depth = 1000;
        camera = MakeCamera(w, h, depth * w / object.size_mm.x(), depth * h / object.size_mm.y(),
                            0.5 * (w - 1), 0.5 * (h - 1), "synth-scene");
        item.pose.t = {0, 0, depth};
        background = cv::Mat(h, w, CV_32FC3, cv::Scalar::all(0));
      } else {
        const int w = sp.width, h = sp.height;
        const double f = 1.2 * std::max(w, h);
        camera = MakeCamera(w, h, f, f, 0.5 * w, 0.5 * h, "synth-scene");
        item.pose.R = RotationFromEulerDeg(sp.rotation_deg);
        // Far enough that the sheet's longer side spans about 70% of the shorter image side.
        const double depth = f * object.size_mm.maxCoeff() / (0.7 * std::min(w, h));
        item.pose.t = {0, 0, depth};
        background = LoadBackground(spec, sp.background, w, h, 120,
                                    "objects." + object.name + ".sheet_photo.background");
        Json corners = Json::array();
        for (const Eigen::Vector2d& c :
             {Eigen::Vector2d(0, 0), Eigen::Vector2d(object.size_mm.x(), 0),
              Eigen::Vector2d(object.size_mm.x(), object.size_mm.y()),
              Eigen::Vector2d(0, object.size_mm.y())}) {
          const Eigen::Vector2d p = Project(camera, item.pose.Apply(flat.Point(c)));
          if (p.x() < 0 || p.y() < 0 || p.x() > w - 1 || p.y() > h - 1)
            Fail(where, "objects." + object.name + ".sheet_photo",
                 "the sheet leaves the photo; use a smaller rotation");
          corners.push_back({std::round(p.x() * 1000) / 1000, std::round(p.y() * 1000) / 1000});
        }
        manifest["corners_px"] = corners;
      }
      const Rendering r = Render(camera, {item}, background, ro);
      WriteRendered(tmp / file, ApplySensor(r.image, 1.0, 0.0, 1.0, seed), 95);
      manifest["images"] = {file};
      manifest["size_mm"] = {object.size_mm.x(), object.size_mm.y()};
      manifest["notes"] = "rendered by synth-scene from " + object.texture.filename().string();
    } else {
      const SurfaceModel surface = SurfaceModel::Heightfield(object.size_mm, object.bumps);
      const ViewRingSpec& v = object.views;
      const double extent = PrincipalExtentMm(surface);
      const Camera camera =
          MakeCamera(v.width, v.height, v.fx, v.fx, 0.5 * v.width, 0.5 * v.height, "synth-scene");
      const cv::Mat background(v.height, v.width, CV_32FC3, cv::Scalar::all(v.background_grey));
      Json images = Json::array();
      ro.ambient = 0.6;
      const std::vector<Eigen::Vector3d> centres = ViewRingCentres(v, extent);
      for (int i = 0; i < v.count; ++i) {
        RenderItem item{&surface, LookAt(centres[i]), texture, {}, 1};
        // A light fixed to the object, so its shading is the same in every view.
        ro.light_direction = item.pose.R * Eigen::Vector3d(0.3, 0.2, 1.0);
        const Rendering r = Render(camera, {item}, background, ro);
        char name[32];
        std::snprintf(name, sizeof(name), "view_%02d.jpg", i);
        WriteRendered(tmp / name, ApplySensor(r.image, 1.0, 0.0, 1.0, seed + i), 90);
        images.push_back(name);
      }
      manifest["images"] = images;
      manifest["extent_mm"] = std::round(extent * 1000) / 1000;
      manifest["camera"] = {{"model", "PINHOLE"},
                            {"width", v.width},
                            {"height", v.height},
                            {"params", {v.fx, v.fx, 0.5 * v.width, 0.5 * v.height}}};
      manifest["notes"] = "heightfield rendered by synth-scene from " +
                          object.texture.filename().string() + ", " + std::to_string(v.count) +
                          " views around it";
    }
    WriteJsonFile(tmp / "object.json", manifest);
  });
}

GroundTruth WritePhoto(const SceneSpec& spec, size_t photo_index, const fs::path& images_dir,
                       const fs::path& gt_dir) {
  const ScenePhoto& p = spec.photos.at(photo_index);
  const std::string field = "photos[" + std::to_string(photo_index) + "]";
  GroundTruth gt;
  gt.image = p.stem + (p.jpeg_quality > 0 ? ".jpg" : ".png");
  gt.camera = PhotoCamera(p);
  std::vector<SurfaceModel> surfaces;
  std::vector<cv::Mat> textures;
  surfaces.reserve(p.instances.size());
  for (const SceneInstance& inst : p.instances) {
    const SceneObject& object = *spec.Find(inst.object);
    surfaces.push_back(InstanceSurface(object, inst));
    textures.push_back(SceneObjectTexture(spec, object));
  }
  std::vector<RenderItem> items;
  for (size_t k = 0; k < p.instances.size(); ++k) {
    const SceneInstance& inst = p.instances[k];
    RenderItem item{&surfaces[k], {}, textures[k], {}, static_cast<uint8_t>(k + 1)};
    item.pose.R = RotationFromEulerDeg(inst.rotation_deg);
    item.pose.t =
        inst.depth_mm * Eigen::Vector3d(PixelToNormalized(gt.camera, inst.center_px).x(),
                                        PixelToNormalized(gt.camera, inst.center_px).y(), 1.0);
    items.push_back(item);
  }
  const cv::Mat background =
      LoadBackground(spec, p.background, p.width, p.height, 128, field + ".background");
  RenderOptions ro;
  ro.supersampling = p.supersampling;
  ro.ambient = p.ambient;
  ro.light_direction = p.light_direction;
  const Rendering r = Render(gt.camera, items, background, ro);
  gt.id_mask = r.id_mask;
  for (size_t k = 0; k < items.size(); ++k) {
    const SceneObject& object = *spec.Find(p.instances[k].object);
    GtObject o;
    o.name = object.name;
    o.id = static_cast<int>(k + 1);
    o.kind = object.kind;
    o.in_database = object.in_database;
    o.surface = surfaces[k];
    o.pose = items[k].pose;
    o.visibility = r.visibility[k];
    o.visibility_mm_per_px = r.visibility_mm_per_px[k];
    o.visible_fraction = r.visible_fraction[k];
    gt.objects.push_back(std::move(o));
  }
  const cv::Mat photo =
      ApplySensor(r.image, p.gain, p.bias, p.noise_sigma, spec.seed * 7919 + photo_index);
  fs::create_directories(images_dir);
  WriteRendered(images_dir / gt.image, photo, p.jpeg_quality);
  WriteGroundTruth(gt_dir / p.stem, gt);
  return gt;
}

void WriteTruthAsResult(const GroundTruth& gt, const fs::path& out_dir, double spacing_mm) {
  ImageResult r;
  r.image = gt.image;
  r.camera = gt.camera;
  std::map<std::string, TriMesh> meshes;
  for (const GtObject& o : gt.objects) {
    if (!o.in_database || o.visible_fraction < kMinVisibleFraction) continue;
    TriMesh mesh = MakeGridMesh(o.surface.size_mm().x(), o.surface.size_mm().y(), spacing_mm);
    for (size_t i = 0; i < mesh.NumVertices(); ++i)
      mesh.vertices[i] = TrueSurfacePoint(o, mesh.uv[i].cast<double>()).cast<float>();
    ResultObject ro;
    ro.name = o.name;
    ro.kind = o.kind;
    ro.score = 1;
    ro.mesh = o.name + ".ply";
    ro.extra = {{"ground_truth", true}, {"visible_fraction", o.visible_fraction}};
    r.objects.push_back(ro);
    meshes[o.name] = std::move(mesh);
  }
  WriteResultFolder(out_dir, r, meshes);
}

}  // namespace defrecon
