#include "results/camera_json.h"

#include "util/error.h"

namespace defrecon {

Json MatrixToJson(const Eigen::Matrix3d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}

Json CameraToJson(const Camera& camera) {
  return {{"width", camera.width},
          {"height", camera.height},
          {"K", MatrixToJson(camera.K)},
          {"distortion", camera.distortion},
          {"source", camera.source}};
}

Eigen::VectorXd JsonVector(const Json& j, const std::string& where, const std::string& field,
                           int size) {
  if (!j.is_array() || (size >= 0 && static_cast<int>(j.size()) != size))
    Fail(where, field,
         size >= 0 ? "expected an array of " + std::to_string(size) + " numbers"
                   : "expected an array of numbers");
  Eigen::VectorXd v(j.size());
  for (size_t i = 0; i < j.size(); ++i)
    v[static_cast<Eigen::Index>(i)] =
        RequireNumber(j[i], where, field + "[" + std::to_string(i) + "]");
  return v;
}

Eigen::Matrix3d JsonMatrix3(const Json& j, const std::string& where, const std::string& field) {
  if (!j.is_array() || j.size() != 3) Fail(where, field, "expected a 3x3 matrix (3 rows)");
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    m.row(r) = JsonVector(j[r], where, field + "[" + std::to_string(r) + "]", 3).transpose();
  return m;
}

Camera CameraFromJson(const Json& j, const std::string& where, const std::string& field) {
  if (!j.is_object()) Fail(where, field, "expected an object {width, height, K, distortion}");
  Camera c;
  const double width =
      RequireNumber(RequireField(j, "width", where + ": " + field), where, field + ".width");
  const double height =
      RequireNumber(RequireField(j, "height", where + ": " + field), where, field + ".height");
  // Before the casts: a double beyond int's range does not convert (1e10 did).
  if (!(width >= 1 && height >= 1 && width <= 65535 && height <= 65535))
    Fail(where, field + ".width/height", "expected 1 to 65535 pixels");
  c.width = static_cast<int>(width);
  c.height = static_cast<int>(height);
  c.K = JsonMatrix3(RequireField(j, "K", where + ": " + field), where, field + ".K");
  if (!(c.K(0, 0) > 0 && c.K(1, 1) > 0)) Fail(where, field + ".K", "expected fx, fy > 0");
  if (j.contains("distortion")) {
    const Eigen::VectorXd d = JsonVector(j["distortion"], where, field + ".distortion", -1);
    c.distortion.assign(d.data(), d.data() + d.size());
  }
  if (j.contains("source")) c.source = RequireString(j["source"], where, field + ".source");
  return c;
}

}  // namespace defrecon
