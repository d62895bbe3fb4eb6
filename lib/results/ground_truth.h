#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "geometry/camera.h"
#include "results/surface.h"
#include "util/json_io.h"

namespace defrecon {

// The ground truth of one rendered photo, GT/<stem>/ (schemas/ground_truth.schema.json):
// ground_truth.json, mask.png (object id per pixel, 0 = background) and one
// <name>.visible.png per object (255 where the template point's front side is seen).
struct GtObject {
  std::string name;
  int id = 0;               // its value in the id mask
  std::string kind;         // "developable" | "non-developable"
  bool in_database = true;  // false for distractors
  SurfaceModel surface = SurfaceModel::Flat({1, 1});
  RigidPose pose;
  // Visibility over the template: pixel (i, j) covers uv [i, i+1) x [j, j+1) * mm_per_px.
  cv::Mat visibility;  // CV_8U
  double visibility_mm_per_px = 1;
  double visible_fraction = 0;  // of the template area
  double DiagonalMm() const { return surface.Diagonal(); }
};

struct GroundTruth {
  std::string image;  // file name of the photo in the images folder
  Camera camera;
  cv::Mat id_mask;  // CV_8U, camera.height x camera.width
  std::vector<GtObject> objects;

  const GtObject* Find(const std::string& name) const;
};

constexpr const char* kGroundTruthFile = "ground_truth.json";

// Writes the folder atomically (ReplaceDirectory) / reads and validates it.
void WriteGroundTruth(const std::filesystem::path& dir, const GroundTruth& gt);
GroundTruth ReadGroundTruth(const std::filesystem::path& dir);

// A heightfield's bumps as ground_truth.json (and scene.json) write them; errors name
// `where` and the field.
std::vector<GaussianBump> BumpsFromJson(const Json& bumps, const std::string& where,
                                        const std::string& field);
Json BumpsToJson(const std::vector<GaussianBump>& bumps);

// True 3D point of template point uv, camera frame, mm. For a non-developable object, uv is
// the heightfield's footprint coordinate (not the database's flattened parameterization).
Eigen::Vector3d TrueSurfacePoint(const GtObject& object, const Eigen::Vector2d& uv);

// Whether the front side of template point uv is seen in the photo (not occluded, not
// facing away, inside the image), from the visibility mask.
bool IsVisible(const GtObject& object, const Eigen::Vector2d& uv);

// Where template point uv appears in the photo (pixels, centres at integers), nullopt when it
// is not visible. Detect-warp measures transfer error and inlier precision with it.
std::optional<Eigen::Vector2d> TrueImagePoint(const GroundTruth& gt, const GtObject& object,
                                              const Eigen::Vector2d& uv);

// Distance from a camera-frame point to the object's true surface (mm).
double DistanceToTrueSurface(const GtObject& object, const Eigen::Vector3d& point);

}  // namespace defrecon
