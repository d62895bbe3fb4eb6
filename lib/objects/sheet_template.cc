#include "objects/sheet_template.h"

#include <Eigen/LU>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "util/error.h"

namespace defrecon {

Eigen::Matrix3d SheetHomography(const std::array<Eigen::Vector2d, 4>& corners,
                                const Eigen::Vector2d& size_mm, double px_per_mm) {
  const double w = size_mm.x() * px_per_mm, h = size_mm.y() * px_per_mm;
  // Sheet corners sit on the outer edges of the corner pixels.
  const std::array<Eigen::Vector2d, 4> dst = {
      Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(w - 0.5, -0.5),
      Eigen::Vector2d(w - 0.5, h - 0.5), Eigen::Vector2d(-0.5, h - 0.5)};
  // Exact four-point homography (h33 = 1) in double precision.
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> b;
  for (int i = 0; i < 4; ++i) {
    const double x = corners[i].x(), y = corners[i].y(), u = dst[i].x(), v = dst[i].y();
    A.row(2 * i) << x, y, 1, 0, 0, 0, -u * x, -u * y;
    A.row(2 * i + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y;
    b(2 * i) = u;
    b(2 * i + 1) = v;
  }
  const Eigen::Matrix<double, 8, 1> hv = A.fullPivLu().solve(b);
  Eigen::Matrix3d out;
  out << hv(0), hv(1), hv(2), hv(3), hv(4), hv(5), hv(6), hv(7), 1.0;
  return out;
}

SheetTemplate BuildSheetTemplate(const cv::Mat& photo, const ObjectManifest& manifest,
                                 const SheetOptions& options, const std::string& where) {
  std::array<Eigen::Vector2d, 4> corners;
  if (manifest.corners_px) {
    corners = *manifest.corners_px;
  } else {
    const double w = photo.cols, h = photo.rows;
    corners = {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(w - 0.5, -0.5),
               Eigen::Vector2d(w - 0.5, h - 0.5), Eigen::Vector2d(-0.5, h - 0.5)};
  }
  SheetTemplate t;
  const Eigen::Vector2d size = manifest.size_mm;
  t.px_per_mm = options.px_per_mm;
  if (t.px_per_mm <= 0) {
    // Same pixel count as the quadrilateral covers in the photo (shoelace area).
    double area = 0;
    for (int i = 0; i < 4; ++i) {
      const auto& a = corners[i];
      const auto& b = corners[(i + 1) % 4];
      area += a.x() * b.y() - b.x() * a.y();
    }
    t.px_per_mm = std::sqrt(std::abs(area) / 2.0 / (size.x() * size.y()));
  }
  const double longer = std::max(size.x(), size.y()) * t.px_per_mm;
  if (longer > options.max_rectified_size) t.px_per_mm *= options.max_rectified_size / longer;
  const int rw = static_cast<int>(std::lround(size.x() * t.px_per_mm));
  const int rh = static_cast<int>(std::lround(size.y() * t.px_per_mm));
  if (rw < 32 || rh < 32)
    Fail(where, "size_mm",
         "rectified sheet of " + std::to_string(rw) + "x" + std::to_string(rh) +
             " px is too small; raise --px-per-mm");
  // Round the scale so the rectified image covers the sheet exactly.
  t.px_per_mm = 0.5 * (rw / size.x() + rh / size.y());
  t.photo_to_rectified = SheetHomography(corners, size, t.px_per_mm);
  cv::Mat H(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) H.at<double>(r, c) = t.photo_to_rectified(r, c);
  // A photo that is the sheet itself (a scan, a crop: no corners, its own resolution) needs
  // no warp, which would only copy it pixel for pixel.
  const bool identity =
      rw == photo.cols && rh == photo.rows &&
      (t.photo_to_rectified - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9;
  cv::Mat valid_rect;
  if (identity) {
    t.rectified = photo.clone();
    valid_rect = cv::Mat(rh, rw, CV_8U, cv::Scalar(255));
  } else {
    cv::warpPerspective(photo, t.rectified, H, cv::Size(rw, rh), cv::INTER_LINEAR,
                        cv::BORDER_CONSTANT, cv::Scalar::all(0));
    // Where the sheet leaves the photo there is no texture: drop features near that border.
    const cv::Mat valid(photo.size(), CV_8U, cv::Scalar(255));
    cv::warpPerspective(valid, valid_rect, H, cv::Size(rw, rh), cv::INTER_NEAREST,
                        cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::erode(valid_rect, valid_rect, cv::Mat(), cv::Point(-1, -1), 4);
  }
  const Features all = ExtractFeatures(t.rectified, options.sift);
  std::vector<int> keep;
  for (size_t i = 0; i < all.size(); ++i) {
    const int x = std::clamp(static_cast<int>(std::lround(all.keypoints[i].x)), 0, rw - 1);
    const int y = std::clamp(static_cast<int>(std::lround(all.keypoints[i].y)), 0, rh - 1);
    if (valid_rect.at<uint8_t>(y, x)) keep.push_back(static_cast<int>(i));
  }
  t.features = SelectFeatures(all, keep);
  if (static_cast<int>(t.features.size()) < options.min_features)
    Fail(where, "features",
         "too few features on the sheet (" + std::to_string(t.features.size()) +
             ", expected at least " + std::to_string(options.min_features) +
             "): a plain or blurred photo cannot be recognised");
  return t;
}

ObjectEntry MakeSheetEntry(const ObjectRecord& record, const Eigen::Vector2d& size_mm,
                           const Features& rectified_features, double px_per_mm, double spacing_mm,
                           int target_vertices, std::optional<ObjectTexture> texture) {
  ObjectEntry e;
  e.record = record;
  const double spacing =
      spacing_mm > 0 ? spacing_mm : GridSpacingFor(size_mm.x(), size_mm.y(), target_vertices);
  e.mesh = MakeGridMesh(size_mm.x(), size_mm.y(), spacing);
  const UvLocator locator(e.mesh, 0.5 / px_per_mm + 1e-3);
  std::vector<int> kept;
  for (size_t i = 0; i < rectified_features.size(); ++i) {
    const Keypoint& k = rectified_features.keypoints[i];
    const Eigen::Vector2d uv = RectifiedPixelToMm(k.x, k.y, px_per_mm);
    const auto on_mesh = locator.Locate(uv.cast<float>());
    if (!on_mesh) continue;  // outside the sheet: only possible on its very border
    Keypoint t = k;
    t.x = static_cast<float>(uv.x());
    t.y = static_cast<float>(uv.y());
    t.scale = static_cast<float>(k.scale / px_per_mm);
    e.features.keypoints.push_back(t);
    e.features.points.emplace_back(t.x, t.y, 0.0f);
    e.features.locations.push_back(*on_mesh);
    kept.push_back(static_cast<int>(i));
  }
  e.features.descriptors = SelectFeatures(rectified_features, kept).descriptors;
  e.texture = std::move(texture);
  return e;
}

}  // namespace defrecon
