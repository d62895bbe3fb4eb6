#include "sft/deformation_model.h"

#include "util/error.h"

namespace defrecon {

AnalyticShape DeformationModel::Start(const SftInput& input, std::string*) const {
  return SolveIsometricShape(input.templ, input.metric, input.warp);
}

std::vector<Eigen::Vector3d> DeformationModel::Refine(const SftInput& input,
                                                      const std::vector<Eigen::Vector3d>& start,
                                                      const RefineOptions& options,
                                                      RefineReport* report) const {
  std::vector<double> parameters;
  std::vector<Eigen::Vector3d> x = RefineVertices(
      input.templ, start, input.observations, input.K, options,
      [&](std::vector<Eigen::Vector3d>& v, double num_observations, ceres::Problem& problem) {
        AddEnergy(input, options, v, parameters, num_observations, problem);
      },
      report);
  if (report) report->model_parameters = parameters;
  return x;
}

std::unique_ptr<DeformationModel> MakeDeformationModel(const Deformation& deformation) {
  deformation.Check("deformation model");
  switch (deformation.kind) {
    case DeformationKind::kIsometric:
      return MakeIsometricModel();
    case DeformationKind::kExtensible:
      return MakeExtensibleModel(*deformation.stiffness);
    case DeformationKind::kConformal:
      return MakeConformalModel();
    case DeformationKind::kRelief:
      return MakeReliefModel();
    case DeformationKind::kRigid:
      return MakeRigidModel();
  }
  Fail("deformation model", "kind", "not registered: " + ToString(deformation.kind));
}

}  // namespace defrecon
