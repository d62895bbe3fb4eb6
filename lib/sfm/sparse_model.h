#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace defrecon {

// A COLMAP sparse reconstruction as model_converter writes it in TXT (cameras.txt,
// images.txt, points3D.txt). Pixel coordinates keep COLMAP's convention (centre of the
// top-left pixel at 0.5).
struct SparseCamera {
  std::string model;
  int width = 0, height = 0;
  std::vector<double> params;
  // Focal length in pixels (the first parameter of every supported model; the mean of fx, fy).
  double FocalLength() const;
};

struct SparseImage {
  std::string name;
  int camera_id = 0;
  Eigen::Quaterniond world_to_camera_rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d world_to_camera_translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d ToCamera(const Eigen::Vector3d& world) const {
    return world_to_camera_rotation * world + world_to_camera_translation;
  }
  Eigen::Vector3d Centre() const {
    return -(world_to_camera_rotation.conjugate() * world_to_camera_translation);
  }
};

struct TrackElement {
  int image_id = 0;
  int point2d = 0;  // index into that image's keypoints, in database order
};

struct SparsePoint {
  int64_t id = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double error_px = 0;  // mean reprojection error over the track
  std::vector<TrackElement> track;
};

struct SparseModel {
  std::map<int, SparseCamera> cameras;
  std::map<int, SparseImage> images;  // registered images only
  std::vector<SparsePoint> points;
  // Mean reprojection error over all observations (COLMAP's own figure).
  double MeanReprojectionError() const;
  size_t NumObservations() const;
};

// Reads a TXT model folder; fails naming the file, the line and what was expected.
SparseModel ReadSparseModelText(const std::filesystem::path& dir);

}  // namespace defrecon
