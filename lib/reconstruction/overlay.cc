#include "reconstruction/overlay.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace defrecon {

namespace {

// Red (0) through yellow (0.5) to green (1), BGR.
cv::Scalar QualityColour(double q) {
  q = std::clamp(q, 0.0, 1.0);
  return q < 0.5 ? cv::Scalar(0, 510 * q, 255) : cv::Scalar(0, 255, 255 * (2 - 2 * q));
}

}  // namespace

cv::Mat DrawOverlay(const cv::Mat& photo, const Camera& camera,
                    const std::vector<OverlayMesh>& meshes) {
  cv::Mat base;
  if (photo.channels() == 1) {
    cv::cvtColor(photo, base, cv::COLOR_GRAY2BGR);
  } else {
    base = photo.clone();
  }
  // Edges are blended so the photo stays readable under dense meshes; names are opaque.
  cv::Mat out = base.clone();
  static const cv::Scalar kColours[] = {{0, 220, 255},  {255, 90, 40}, {60, 230, 60},
                                        {220, 60, 220}, {40, 40, 255}, {255, 220, 0}};
  cv::Mat K(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K.at<double>(r, c) = camera.K(r, c);
  const double thickness = std::max(1.0, out.cols / 800.0);
  for (size_t m = 0; m < meshes.size(); ++m) {
    const TriMesh& mesh = meshes[m].mesh;
    if (mesh.vertices.empty()) continue;
    std::vector<cv::Point3d> points;
    for (const auto& v : mesh.vertices) points.emplace_back(v.x(), v.y(), v.z());
    std::vector<cv::Point2d> pixels;
    cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, camera.distortion, pixels);
    const cv::Scalar colour = kColours[m % 6];
    const bool quality = mesh.quality.size() == mesh.vertices.size();
    for (const auto& [a, b] : MeshEdges(mesh))
      cv::line(out, pixels[a], pixels[b],
               quality ? QualityColour(0.5 * (mesh.quality[a] + mesh.quality[b])) : colour,
               static_cast<int>(thickness), cv::LINE_AA);
    cv::addWeighted(out, 0.55, base, 0.45, 0.0, out);
    base = out.clone();
    cv::Point2d centre(0, 0);
    for (const auto& p : pixels) centre += p;
    centre *= 1.0 / pixels.size();
    const double scale = 0.6 * thickness;
    std::string label = meshes[m].name;
    if (meshes[m].confidence >= 0)
      label +=
          " " + std::to_string(static_cast<int>(std::lround(100 * meshes[m].confidence))) + "%";
    cv::putText(out, label, centre, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0),
                static_cast<int>(3 * thickness), cv::LINE_AA);
    cv::putText(out, label, centre, cv::FONT_HERSHEY_SIMPLEX, scale, colour,
                static_cast<int>(thickness), cv::LINE_AA);
  }
  return out;
}

}  // namespace defrecon
