#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "geometry/mesh.h"
#include "model/object_model.h"
#include "sft/isometric_sft.h"
#include "sft/refinement.h"

namespace defrecon {

// What shape-from-template knows of one object in one photo.
struct SftInput {
  const TriMesh& templ;                        // T (vertices, mm) and its parameterization P
  const std::vector<Eigen::Matrix2d>& metric;  // G of P -> T at each vertex
  std::function<WarpSample(const Eigen::Vector2d&)> warp;  // P -> normalised image coordinates
  const std::vector<MeshObservation>& observations;        // the warp's inlier matches
  Eigen::Matrix3d K;
  double inlier_threshold_px = 8;  // for the pose of a rigid start
};

// A deformation model of an object's material: the analytical start of the reconstruction
// from the warp, and the deformation energy its refinement minimises beside the
// reprojection. One file per model (its header comment cites the model's source), registered
// in MakeDeformationModel.
class DeformationModel {
 public:
  virtual ~DeformationModel() = default;
  virtual DeformationKind kind() const = 0;
  // Every vertex in the camera frame; empty vertices, with `reason`, when the data give none.
  // By default the isometric solution (SolveIsometricShape), the start of every model whose
  // deformation is small against a bend.
  virtual AnalyticShape Start(const SftInput& input, std::string* reason) const;
  // The model's energy over the vertex blocks (RefineVertices' DeformationEnergy) and the
  // model's own unknowns, which it sizes in `parameters` before adding blocks on them (they
  // end in RefineReport::model_parameters).
  virtual void AddEnergy(const SftInput& input, const RefineOptions& options,
                         std::vector<Eigen::Vector3d>& x, std::vector<double>& parameters,
                         double num_observations, ceres::Problem& problem) const = 0;
  // The refinement from `start`: by default every vertex, with the reprojection and AddEnergy.
  virtual std::vector<Eigen::Vector3d> Refine(const SftInput& input,
                                              const std::vector<Eigen::Vector3d>& start,
                                              const RefineOptions& options,
                                              RefineReport* report) const;
};

// The model of `deformation` with its parameters (checked).
std::unique_ptr<DeformationModel> MakeDeformationModel(const Deformation& deformation);

// The models' factories, one per file.
std::unique_ptr<DeformationModel> MakeIsometricModel();
std::unique_ptr<DeformationModel> MakeExtensibleModel(double stiffness);
std::unique_ptr<DeformationModel> MakeConformalModel();
std::unique_ptr<DeformationModel> MakeReliefModel();
std::unique_ptr<DeformationModel> MakeRigidModel();

// The template T posed rigidly by PnP on the observations (RANSAC on minimal sets, then
// Levenberg-Marquardt on the consensus): what the rigid model starts from, and the second
// start the other models try. Empty when too few observations agree or the pose puts part of
// the surface behind the camera. `refine` false skips the Levenberg-Marquardt step (for a
// caller that refines the pose itself). Defined beside the rolled poses (rolled_start.cc).
std::vector<Eigen::Vector3d> PoseTemplate(const SftInput& input, bool refine = true);

}  // namespace defrecon
