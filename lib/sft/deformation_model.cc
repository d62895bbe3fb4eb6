#include "sft/deformation_model.h"

#include <opencv2/calib3d.hpp>

#include "util/error.h"

namespace defrecon {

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
    case DeformationKind::kRigid:
      return MakeRigidModel();
  }
  Fail("deformation model", "kind", "not registered: " + ToString(deformation.kind));
}

std::vector<Eigen::Vector3d> PoseTemplate(const SftInput& input, bool refine) {
  constexpr int kMinPoints = 6;
  const TriMesh& templ = input.templ;
  if (static_cast<int>(input.observations.size()) < kMinPoints) return {};
  std::vector<Eigen::Vector3d> T;
  for (const Eigen::Vector3f& v : templ.vertices) T.push_back(v.cast<double>());
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const MeshObservation& o : input.observations) {
    const Eigen::Vector3d t = PointOn(templ, T, o);
    object.emplace_back(t.x(), t.y(), t.z());
    image.emplace_back(o.pixel.x(), o.pixel.y());
  }
  cv::Matx33d k;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) k(r, c) = input.K(r, c);
  cv::Mat rvec, tvec;
  std::vector<int> agree;
  if (!cv::solvePnPRansac(object, image, k, cv::noArray(), rvec, tvec, false, 200,
                          input.inlier_threshold_px, 0.999, agree, cv::SOLVEPNP_AP3P) ||
      static_cast<int>(agree.size()) < kMinPoints)
    return {};
  if (refine) {
    std::vector<cv::Point3d> object_in;
    std::vector<cv::Point2d> image_in;
    for (int i : agree) {
      object_in.push_back(object[static_cast<size_t>(i)]);
      image_in.push_back(image[static_cast<size_t>(i)]);
    }
    cv::solvePnPRefineLM(object_in, image_in, k, cv::noArray(), rvec, tvec);
  }
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  for (Eigen::Vector3d& v : T) {
    const cv::Vec3d p = R * cv::Vec3d(v.x(), v.y(), v.z()) + cv::Vec3d(tvec);
    if (!(p[2] > 0)) return {};
    v = {p[0], p[1], p[2]};
  }
  return T;
}

}  // namespace defrecon
