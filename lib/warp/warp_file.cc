#include "warp/warp_file.h"

#include <limits>

#include "util/error.h"
#include "util/files.h"
#include "util/json_io.h"

namespace defrecon {
namespace {

Json Vec(const Eigen::Vector2d& v) { return Json::array({v.x(), v.y()}); }

Json Points(const std::vector<Eigen::Vector2d>& points) {
  Json a = Json::array();
  for (const auto& p : points) a.push_back(Vec(p));
  return a;
}

Json Matches(const std::vector<WarpMatch>& matches) {
  Json a = Json::array();
  for (const WarpMatch& m : matches)
    a.push_back({{"object_feature", m.object_feature},
                 {"query_feature", m.query_feature},
                 {"uv", Vec(m.uv)},
                 {"px", Vec(m.px)},
                 {"px_undistorted", Vec(m.px_undistorted)},
                 {"residual_px", m.residual_px}});
  return a;
}

// Field readers that name the file and the dotted field on failure.
class Reader {
 public:
  explicit Reader(std::string where) : where_(std::move(where)) {}

  const Json& Field(const Json& object, const std::string& key, const std::string& prefix) const {
    if (!object.is_object()) Fail(where_, prefix, "expected an object");
    auto it = object.find(key);
    if (it == object.end()) Fail(where_, Join(prefix, key), "missing required field");
    return *it;
  }
  double Number(const Json& object, const std::string& key, const std::string& prefix) const {
    return RequireNumber(Field(object, key, prefix), where_, Join(prefix, key));
  }
  int64_t Integer(const Json& object, const std::string& key, const std::string& prefix) const {
    const Json& v = Field(object, key, prefix);
    if (!v.is_number_integer())
      Fail(where_, Join(prefix, key), "expected an integer, got " + v.dump());
    return v.get<int64_t>();
  }
  // A count or index that must fit an int: checked before the cast.
  int Count(const Json& object, const std::string& key, const std::string& prefix) const {
    return static_cast<int>(RequireInteger(Field(object, key, prefix), where_, Join(prefix, key), 0,
                                           std::numeric_limits<int>::max()));
  }
  std::string String(const Json& object, const std::string& key, const std::string& prefix) const {
    return RequireString(Field(object, key, prefix), where_, Join(prefix, key));
  }
  const Json& Array(const Json& object, const std::string& key, const std::string& prefix,
                    size_t size = 0) const {
    const Json& v = Field(object, key, prefix);
    if (!v.is_array() || (size && v.size() != size))
      Fail(where_, Join(prefix, key),
           "expected an array" + (size ? " of " + std::to_string(size) : std::string()));
    return v;
  }
  Eigen::Vector2d Vector(const Json& v, const std::string& field) const {
    if (!v.is_array() || v.size() != 2) Fail(where_, field, "expected [x, y]");
    return {RequireNumber(v[0], where_, field + "[0]"), RequireNumber(v[1], where_, field + "[1]")};
  }
  Eigen::Vector2d Vector(const Json& object, const std::string& key,
                         const std::string& prefix) const {
    return Vector(Field(object, key, prefix), Join(prefix, key));
  }
  std::vector<Eigen::Vector2d> VectorList(const Json& object, const std::string& key,
                                          const std::string& prefix) const {
    const Json& a = Array(object, key, prefix);
    std::vector<Eigen::Vector2d> v;
    for (size_t i = 0; i < a.size(); ++i)
      v.push_back(Vector(a[i], Join(prefix, key) + "[" + std::to_string(i) + "]"));
    return v;
  }
  std::vector<WarpMatch> MatchList(const Json& object, const std::string& key,
                                   int num_object_features, int num_query_features) const {
    const Json& a = Array(object, key, "");
    std::vector<WarpMatch> matches;
    for (size_t i = 0; i < a.size(); ++i) {
      const std::string f = key + "[" + std::to_string(i) + "]";
      WarpMatch m;
      m.object_feature = Count(a[i], "object_feature", f);
      m.query_feature = Count(a[i], "query_feature", f);
      if (m.object_feature < 0 || m.object_feature >= num_object_features)
        Fail(where_, f + ".object_feature", "expected an index below num_object_features");
      if (m.query_feature < 0 || m.query_feature >= num_query_features)
        Fail(where_, f + ".query_feature", "expected an index below num_query_features");
      m.uv = Vector(a[i], "uv", f);
      m.px = Vector(a[i], "px", f);
      m.px_undistorted = Vector(a[i], "px_undistorted", f);
      m.residual_px = Number(a[i], "residual_px", f);
      matches.push_back(m);
    }
    return matches;
  }
  const std::string& where() const { return where_; }

 private:
  static std::string Join(const std::string& prefix, const std::string& key) {
    return prefix.empty() ? key : prefix + "." + key;
  }
  std::string where_;
};

}  // namespace

std::string ToString(WarpStatus status) {
  return status == WarpStatus::kAccepted ? "accepted" : "rejected";
}

void WriteWarpFile(const std::filesystem::path& path, const WarpResult& r) {
  Json j = {{"format_version", kWarpFormatVersion},
            {"name", r.name},
            {"object_id", r.object_id},
            {"rank", r.rank},
            {"score", r.score},
            {"status", ToString(r.status)},
            {"template_box_mm", {Vec(r.box_min), Vec(r.box_max)}},
            {"num_query_features", r.num_query_features},
            {"num_object_features", r.num_object_features},
            {"num_putative", r.num_putative},
            {"num_guided", r.num_guided},
            {"num_inliers", r.inliers.size()}};
  if (r.status == WarpStatus::kRejected) j["reason"] = r.reason;
  if (r.has_warp) {
    Json weights = Json::array();
    for (int k = 0; k < r.warp.kernel_weights().rows(); ++k)
      weights.push_back({r.warp.kernel_weights()(k, 0), r.warp.kernel_weights()(k, 1)});
    Json affine = Json::array();
    for (int row = 0; row < 2; ++row)
      affine.push_back({r.warp.affine()(row, 0), r.warp.affine()(row, 1), r.warp.affine()(row, 2)});
    j["warp"] = {{"model", "thin-plate-spline"},
                 {"maps", "template_mm_to_undistorted_px"},
                 {"grid", {r.grid_nx, r.grid_ny}},
                 {"origin", Vec(r.warp.origin())},
                 {"scale", r.warp.scale()},
                 {"centres", Points(r.warp.centres())},
                 {"kernel_weights", weights},
                 {"affine", affine},
                 {"smoothing",
                  {{"mu", r.mu}, {"method", ToString(r.smoothing)}, {"cv_px2", r.cv_score_px2}}},
                 {"matched_region", Points(r.matched_region)},
                 {"min_jacobian_det", r.min_jacobian_det}};
  }
  j["inliers"] = Matches(r.inliers);
  j["outliers"] = Matches(r.outliers);
  Json timings = Json::object();
  for (const auto& [stage, ms] : r.timings_ms) timings[stage] = ms;
  j["timings_ms"] = timings;
  WriteJsonFile(path, j);
}

WarpResult ReadWarpFile(const std::filesystem::path& path) {
  const Reader in(path.string());
  const Json j = ReadJsonFile(path);
  if (!j.is_object()) Fail(in.where(), "", "expected a JSON object");
  const int64_t version = in.Integer(j, "format_version", "");
  if (version != kWarpFormatVersion)
    Fail(in.where(), "format_version",
         "expected " + std::to_string(kWarpFormatVersion) + ", got " + std::to_string(version) +
             " (rerun detect-warp)");
  WarpResult r;
  r.name = in.String(j, "name", "");
  // The name becomes a file name (OUT/<stem>/<name>.ply): never a path.
  if (!IsObjectName(r.name))
    Fail(in.where(), "name", "\"" + r.name + "\" is not an object name ([a-z0-9_-]+)");
  r.object_id = in.Integer(j, "object_id", "");
  r.rank = in.Count(j, "rank", "");
  r.score = in.Number(j, "score", "");
  const std::string status = in.String(j, "status", "");
  if (status == "accepted") {
    r.status = WarpStatus::kAccepted;
  } else if (status == "rejected") {
    r.status = WarpStatus::kRejected;
    r.reason = in.String(j, "reason", "");
  } else {
    Fail(in.where(), "status", "expected \"accepted\" or \"rejected\", got \"" + status + "\"");
  }
  const Json& box = in.Array(j, "template_box_mm", "", 2);
  r.box_min = in.Vector(box[0], "template_box_mm[0]");
  r.box_max = in.Vector(box[1], "template_box_mm[1]");
  r.num_query_features = in.Count(j, "num_query_features", "");
  r.num_object_features = in.Count(j, "num_object_features", "");
  r.num_putative = in.Count(j, "num_putative", "");
  if (j.contains("num_guided")) r.num_guided = in.Count(j, "num_guided", "");

  if (j.contains("warp")) {
    const Json& w = j["warp"];
    const std::string maps = in.String(w, "maps", "warp");
    if (maps != "template_mm_to_undistorted_px")
      Fail(in.where(), "warp.maps", "expected \"template_mm_to_undistorted_px\"");
    const Json& grid = in.Array(w, "grid", "warp", 2);
    if (!grid[0].is_number_integer() || !grid[1].is_number_integer())
      Fail(in.where(), "warp.grid", "expected [nx, ny] integers");
    r.grid_nx = static_cast<int>(RequireInteger(grid[0], in.where(), "warp.grid[0]", 2, 1000));
    r.grid_ny = static_cast<int>(RequireInteger(grid[1], in.where(), "warp.grid[1]", 2, 1000));
    std::vector<Eigen::Vector2d> centres = in.VectorList(w, "centres", "warp");
    if (centres.size() != static_cast<size_t>(r.grid_nx) * r.grid_ny || centres.size() < 4)
      Fail(in.where(), "warp.centres", "expected grid[0] x grid[1] centres");
    const std::vector<Eigen::Vector2d> weights = in.VectorList(w, "kernel_weights", "warp");
    if (weights.size() != centres.size())
      Fail(in.where(), "warp.kernel_weights", "expected one [ax, ay] per centre");
    Eigen::MatrixX2d a(weights.size(), 2);
    for (size_t k = 0; k < weights.size(); ++k) a.row(k) = weights[k].transpose();
    const Json& affine = in.Array(w, "affine", "warp", 2);
    Eigen::Matrix<double, 2, 3> m;
    for (int row = 0; row < 2; ++row) {
      const std::string f = "warp.affine[" + std::to_string(row) + "]";
      if (!affine[row].is_array() || affine[row].size() != 3)
        Fail(in.where(), f, "expected 3 numbers");
      for (int c = 0; c < 3; ++c) m(row, c) = RequireNumber(affine[row][c], in.where(), f);
    }
    const double scale = in.Number(w, "scale", "warp");
    if (!(scale > 0)) Fail(in.where(), "warp.scale", "expected a positive number");
    r.warp = TpsWarp(std::move(centres), in.Vector(w, "origin", "warp"), scale, a, m);
    r.has_warp = true;
    const Json& s = in.Field(w, "smoothing", "warp");
    r.mu = in.Number(s, "mu", "warp.smoothing");
    const std::string method = in.String(s, "method", "warp.smoothing");
    if (method == ToString(SmoothingMethod::kFixed)) {
      r.smoothing = SmoothingMethod::kFixed;
    } else if (method == ToString(SmoothingMethod::kLeaveOneOutCv)) {
      r.smoothing = SmoothingMethod::kLeaveOneOutCv;
    } else {
      Fail(in.where(), "warp.smoothing.method", "expected \"fixed\" or \"leave-one-out-cv\"");
    }
    r.cv_score_px2 = in.Number(s, "cv_px2", "warp.smoothing");
    r.matched_region = in.VectorList(w, "matched_region", "warp");
    r.min_jacobian_det = in.Number(w, "min_jacobian_det", "warp");
  } else if (r.status == WarpStatus::kAccepted) {
    Fail(in.where(), "warp", "an accepted hypothesis must have a warp");
  }
  r.inliers = in.MatchList(j, "inliers", r.num_object_features, r.num_query_features);
  r.outliers = in.MatchList(j, "outliers", r.num_object_features, r.num_query_features);
  if (j.contains("timings_ms")) {
    const Json& t = j["timings_ms"];
    if (!t.is_object()) Fail(in.where(), "timings_ms", "expected an object");
    for (const auto& [stage, ms] : t.items())
      r.timings_ms[stage] = RequireNumber(ms, in.where(), "timings_ms." + stage);
  }
  return r;
}

std::filesystem::path WarpPath(const std::filesystem::path& stem_dir, const std::string& name) {
  return stem_dir / "warps" / WarpFileName(name);
}

std::string WarpFileName(const std::string& name) { return name + ".json"; }

void WriteWarpFolder(const std::filesystem::path& stem_dir,
                     const std::vector<WarpResult>& results) {
  ReplaceDirectory(stem_dir / "warps", [&](const std::filesystem::path& tmp) {
    for (const WarpResult& r : results) WriteWarpFile(tmp / WarpFileName(r.name), r);
  });
}

}  // namespace defrecon
