#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace defrecon {

// A pinhole camera with OpenCV's distortion model, in pixels.
struct Camera {
  int width = 0;
  int height = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  std::vector<double> distortion;  // k1 k2 p1 p2 [k3 ...], empty for none
  std::string source;              // the file it came from, or "default"

  double fx() const { return K(0, 0); }
  double fy() const { return K(1, 1); }
  double cx() const { return K(0, 2); }
  double cy() const { return K(1, 2); }
  // DefaultCamera's guess for a photo without calibration.
  bool IsDefault() const { return source == "default"; }
};

// fx = fy = 1.2 max(w, h), principal point at the image centre: the guess for photos without
// camera.yml (a 43 mm lens in 35 mm-film terms, as on phones and compact cameras).
Camera DefaultCamera(int width, int height);

// OpenCV calibration file (YAML or XML) with camera_matrix, distortion_coefficients,
// image_width, image_height, as the calibration sample writes it.
Camera ReadOpenCvCamera(const std::filesystem::path& path);
void WriteOpenCvCamera(const std::filesystem::path& path, const Camera& camera);

// The camera of one image: `override_path` if given, else "<dir>/<stem>.camera.yml", else
// "<dir>/camera.yml", else the default for the image size (is_default set).
Camera ResolveCamera(const std::filesystem::path& image, int width, int height,
                     const std::filesystem::path& override_path, bool* is_default);
// The files ResolveCamera would look at, in its order (those that exist and the override).
std::vector<std::filesystem::path> CameraFiles(const std::filesystem::path& image,
                                               const std::filesystem::path& override_path);

// Removes distortion from pixel coordinates (result still in pixels, through K).
std::vector<Eigen::Vector2d> UndistortPixels(const Camera& camera,
                                             const std::vector<Eigen::Vector2d>& pixels);
// The same for a whole image (the image itself when the camera has no distortion).
cv::Mat UndistortImage(const Camera& camera, const cv::Mat& image);

// Pixel -> normalised coordinates K^-1 (x; 1), assuming undistorted pixels.
Eigen::Vector2d PixelToNormalized(const Camera& camera, const Eigen::Vector2d& pixel);
Eigen::Vector2d Project(const Camera& camera, const Eigen::Vector3d& point);

}  // namespace defrecon
