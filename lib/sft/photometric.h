#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "geometry/mesh.h"
#include "model/object_model.h"
#include "sft/refinement.h"  // MeshObservation, ceres::Problem

namespace defrecon {

// Dense photometric alignment of the template's texture with the photo: where features are
// too few (a small or low-texture sheet, a part turned away from the matches), the texture's
// edges still say where each part of the surface projects.

// A texture point where the intensity changes (an edge or a corner) located on the mesh, with
// the texture's grey level there at about the photo's resolution.
struct TextureSample {
  int face = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  double intensity = 0;
};

struct PhotometricOptions {
  // Extensible objects always (their stretch is what sparse matches determine least: make
  // eval's rubber 0.11-1.39% -> 0.06-0.34% scale-aligned at 8735020); objects of the other
  // deformable models with at most `max_inliers` inliers only when `enabled` (on the hard
  // sets at 8735020 it lowered errors a little, mean 0.002-0.035 points of the diagonal, at
  // about 15% more time per object; README, measured accuracy). Never rigid objects, nor
  // photos without calibration.
  bool extensible = true;
  bool enabled = false;
  int max_inliers = 200;
  // The photo's other reconstructed objects hide what they cover of an object (its texture
  // is not compared with theirs there); false: each object seen alone.
  bool other_objects_occlude = true;
  // Whether an object of `kind` with `inliers` gets the stage.
  bool Applies(DeformationKind kind, int inliers) const;
  // The family's weight against the reprojection: each sample's residual is in units of
  // `intensity_sigma` grey levels, weighted by weight * sqrt(num_observations / samples).
  double weight = 1.0;
  double intensity_sigma = 8;
  double huber = 2.0;  // robust loss scale, in sigmas (occluders, specularities)
  // Prior scale of the shading's light part |a| (against the ambient part a0, about 1).
  double shading_sigma = 1.0;
  int max_samples = 1500;      // the strongest edge of each cell of a grid over P
  double photo_blur_px = 1.5;  // Gaussian blur of photo and texture (the alignment's reach)
  double min_gradient = 3;     // grey levels per photo pixel for a texture point to be sampled
  int max_iterations = 15;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// The photo in grey levels, undistorted, blurred, ready for bicubic lookups with derivatives.
class PhotometricImage {
 public:
  PhotometricImage(const cv::Mat& grey, double blur_px);
  ~PhotometricImage();
  PhotometricImage(const PhotometricImage&) = delete;
  PhotometricImage& operator=(const PhotometricImage&) = delete;
  int width() const;
  int height() const;
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Median photo pixels per template millimetre over the mesh edges of `shape` (camera frame).
double ProjectedScale(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& shape,
                      const Eigen::Matrix3d& K);

// Samples of `texture` (grey; texture pixel (x, y) at P = ((x + 0.5), (y + 0.5)) / px_per_mm),
// brought to `photo_px_per_mm` (the photo's scale of the object) and blurred like the photo.
std::vector<TextureSample> SampleTexture(const TriMesh& mesh, const cv::Mat& texture,
                                         double px_per_mm, double photo_px_per_mm,
                                         const PhotometricOptions& options);

// Other surfaces of the photo, camera frame (its other objects, reconstructed): what they
// cover of an object is hidden whichever side they turn to the camera.
using Occluders = std::vector<const TriMesh*>;

// Which samples `shape` shows to the camera: on a face turned to it as the matched faces are
// (the textured side), not at a grazing angle, not behind another part of the shape nor
// behind one of `occluders`, inside the photo. `occluded` (optional) counts the samples that
// only the occluders hide.
std::vector<char> VisibleSamples(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& shape,
                                 const std::vector<TextureSample>& samples,
                                 const std::vector<MeshObservation>& observations,
                                 const Eigen::Matrix3d& K, int width, int height,
                                 const Occluders& occluders = {}, int* occluded = nullptr);

// Fewer visible samples than this add no photometric energy (a shading fit needs more).
constexpr int kMinPhotometricSamples = 10;

// The photometric energy on the visible samples: texture grey level times a first-order
// shading of the face normal (a0 + a . n, Lambertian light with ambient) plus a bias, against
// the photo at the sample's projection. `shading` (5 unknowns) is initialised by least squares
// at x; it must outlive the solve. Nothing is added under kMinPhotometricSamples.
void AddPhotometricEnergy(const TriMesh& mesh, std::vector<Eigen::Vector3d>& x,
                          const std::vector<TextureSample>& samples,
                          const std::vector<char>& visible, const PhotometricImage& photo,
                          const Eigen::Matrix3d& K, const PhotometricOptions& options,
                          double num_observations, std::vector<double>& shading,
                          ceres::Problem& problem);

}  // namespace defrecon
