#include "objects/sheet_template.h"

#include <Eigen/LU>
#include <algorithm>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "features/feature_file.h"
#include "imageio/image_io.h"
#include "util/error.h"
#include "util/files.h"
#include "util/option_check.h"
#include "util/progress.h"

namespace defrecon {

void SheetOptions::Check() const {
  CheckAtLeast("SheetOptions", "px_per_mm", px_per_mm, 0);
  CheckAtLeast("SheetOptions", "max_rectified_size", max_rectified_size, 1);
  CheckAtLeast("SheetOptions", "min_features", min_features, 0);
  sift.Check();
}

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
  options.Check();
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

std::string BuildSheetTemplateFolder(const ObjectManifest& m, const SheetOptions& options,
                                     const std::string& recipe, const std::filesystem::path& dir,
                                     TemplateDescription t) {
  Stopwatch clock;
  const std::filesystem::path photo_path = m.ImagePath(0);
  const cv::Mat photo = ReadImage(photo_path, false);
  if (m.corners_px) {
    for (int i = 0; i < 4; ++i) {
      const auto& c = (*m.corners_px)[i];
      const double margin = 0.25 * std::max(photo.cols, photo.rows);
      if (c.x() < -margin || c.y() < -margin || c.x() > photo.cols + margin ||
          c.y() > photo.rows + margin)
        Fail(m.file.string(), "corners_px[" + std::to_string(i) + "]",
             "far outside the " + std::to_string(photo.cols) + "x" + std::to_string(photo.rows) +
                 " photo " + photo_path.string());
    }
  }
  const SheetTemplate sheet = BuildSheetTemplate(photo, m, options, photo_path.string());
  t.width_mm = m.size_mm.x();
  t.height_mm = m.size_mm.y();
  t.px_per_mm = sheet.px_per_mm;
  Json h = Json::array();
  for (int r = 0; r < 3; ++r)
    h.push_back({sheet.photo_to_rectified(r, 0), sheet.photo_to_rectified(r, 1),
                 sheet.photo_to_rectified(r, 2)});
  t.extra = {{"recipe", recipe},
             {"photo", photo_path.string()},
             {"photo_size", {photo.cols, photo.rows}},
             {"photo_to_rectified", h},
             {"rectified_size", {sheet.rectified.cols, sheet.rectified.rows}},
             {"num_features", sheet.features.size()},
             {"time_ms", clock.Ms()}};
  ReplaceDirectory(dir, [&](const std::filesystem::path& tmp) {
    t.dir = tmp;
    WriteFeatureFile(tmp / t.features_file, sheet.features);
    // JPEG: the texture is only looked at (and exported with the mesh), and PNG encoding
    // was a large part of ingesting one-photo sheets.
    WriteImage(tmp / t.texture_file, sheet.rectified, 95);
    WriteTemplateDescription(t);
  });
  return "built, " + std::to_string(sheet.features.size()) + " features, " +
         std::to_string(sheet.rectified.cols) + "x" + std::to_string(sheet.rectified.rows) +
         " px sheet";
}

ObjectEntry MakeSheetEntryFromTemplate(const TemplateDescription& t, double spacing_mm,
                                       int target_vertices) {
  const Features features = ReadFeatureFile(t.dir / t.features_file);
  std::optional<ObjectTexture> texture;
  if (!t.texture_file.empty()) {
    const std::filesystem::path file = t.dir / t.texture_file;
    ObjectTexture tex;
    tex.data = ReadBinaryFile(file);
    const cv::Mat image = DecodeImage(tex.data.data(), tex.data.size(), false, file.string());
    tex.format =
        DetectImageFormat(tex.data.data(), tex.data.size(), file.string()) == ImageFormat::kJpeg
            ? "jpg"
            : "png";
    tex.width = image.cols;
    tex.height = image.rows;
    tex.px_per_mm = t.px_per_mm;
    texture = std::move(tex);
  }
  ObjectEntry e = MakeSheetEntry(t.record, {t.width_mm, t.height_mm}, features, t.px_per_mm,
                                 spacing_mm, target_vertices, std::move(texture));
  if (e.features.size() == 0)
    Fail((t.dir / t.features_file).string(), "", "no feature lies on the sheet");
  return e;
}

}  // namespace defrecon
