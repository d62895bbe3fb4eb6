#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "results/ground_truth.h"
#include "results/surface.h"

namespace defrecon {

// A scene specification (schemas/scene.schema.json): the objects, how their ingest folders are
// photographed, and the query photos with their instances. Paths are relative to the file.

// How a developable object's one database photo is taken.
struct SheetPhotoSpec {
  bool angled = false;  // false: the sheet fills the photo exactly (no corners_px)
  int width = 1000;     // photo width in pixels (fronto: the height follows the sheet)
  int height = 750;     // angled only
  Eigen::Vector3d rotation_deg = Eigen::Vector3d(25, -20, 5);  // angled only
  std::string background;                                      // angled only; empty: plain grey
};

// How a non-developable object's views are taken: a ring of cameras looking at its centre.
struct ViewRingSpec {
  int count = 14;
  int width = 1024, height = 768;
  double fx = 900;
  double elevation_deg = 45;  // alternate views are 15 degrees higher
  double distance_mm = 0;     // 0: the object's extent spans 80% of the shorter image side
  double background_grey = 110;
};

struct SceneObject {
  std::string name;
  std::string kind;  // developable | non-developable
  std::string material = "paper";
  // The manifest's deformation model and stiffness; empty / unset: not written.
  std::string deformation;
  std::optional<double> stiffness;
  bool in_database = true;  // false: a distractor, no object folder
  std::filesystem::path texture;
  double texture_contrast = 1;  // (0, 1]: the texture's contrast about its mean, low = few features
  Eigen::Vector2d size_mm = Eigen::Vector2d::Ones();
  std::vector<GaussianBump> bumps;  // non-developable
  SheetPhotoSpec sheet_photo;
  ViewRingSpec views;
};

struct SceneInstance {
  std::string object;
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();  // where the template centre projects
  double depth_mm = 800;
  // Developable: the bend (generalised cylinder); empty curvature = flat.
  double bend_direction_deg = 0;
  std::vector<double> curvature_per_mm;
  // Developable: a stretch or a conformal map of the flat plane before the bend (PlaneMap).
  std::optional<Eigen::Vector2d> stretch_scale;
  double stretch_direction_deg = 0;
  std::optional<double> conformal_scale_change;
  std::optional<double> conformal_direction_deg;  // unset: towards the corner (W, H)
  // Non-developable: the heightfield in this photo (a deformed object); empty = the object's.
  std::vector<GaussianBump> bumps;
};

struct ScenePhoto {
  std::string stem;
  int width = 1280, height = 720;
  double fx = 1400, fy = 0, cx = -1, cy = -1;  // fy 0: = fx; cx, cy < 0: the image centre
  std::string background;                      // empty: plain grey
  std::vector<SceneInstance> instances;
  double gain = 1, bias = 0, noise_sigma = 2;
  int jpeg_quality = 90;  // 0: PNG
  int supersampling = 3;
  double ambient = 0.55;
  Eigen::Vector3d light_direction = Eigen::Vector3d(0.3, 0.4, 1.0);
};

struct SceneSpec {
  std::filesystem::path file;
  uint64_t seed = 1;
  std::vector<SceneObject> objects;
  std::vector<ScenePhoto> photos;

  const SceneObject* Find(const std::string& name) const;
  std::filesystem::path Resolve(const std::string& relative) const;
};

// Reads and validates; errors name the file and the field.
SceneSpec ReadSceneSpec(const std::filesystem::path& path);

// OBJECTS/<name>/ in the ingest layout (object.json + photos), replaced atomically.
void WriteObjectFolder(const SceneSpec& spec, const SceneObject& object,
                       const std::filesystem::path& objects_dir);

// The photo's pinhole camera (no distortion).
Camera PhotoCamera(const ScenePhoto& photo);

// IMAGES/camera.yml when every photo shares one camera, else IMAGES/<stem>.camera.yml each.
void WritePhotoCameras(const SceneSpec& spec, const std::filesystem::path& images_dir);

// IMAGES/<stem>.jpg (or .png) and GT/<stem>/; returns the ground truth written.
GroundTruth WritePhoto(const SceneSpec& spec, size_t photo_index,
                       const std::filesystem::path& images_dir,
                       const std::filesystem::path& gt_dir);

// The ground truth written as a result OUT/<stem>/ (result.json + one grid mesh per database
// object counted by evaluate, vertices on the true surface): evaluate's zero point, and a
// stand-in for reconstruct when testing the tools downstream.
void WriteTruthAsResult(const GroundTruth& gt, const std::filesystem::path& out_dir,
                        double spacing_mm);

// The surface of an object instance (bend or heightfield) and its pose for a photo's camera.
SurfaceModel InstanceSurface(const SceneObject& object, const SceneInstance& instance);

// Longest side of the principal-axes bounding box of a surface (extent_mm of
// schemas/object.schema.json).
double PrincipalExtentMm(const SurfaceModel& surface);

// The camera centres of a non-developable object's views in its local frame (mm), view i at
// index i: where synth-scene renders them from, and the truth a template's metric scale is
// checked against (the distances between the cameras COLMAP registered).
std::vector<Eigen::Vector3d> ViewRingCentres(const ViewRingSpec& views, double extent_mm);

}  // namespace defrecon
