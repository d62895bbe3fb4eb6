// Isometric: the surface bends but does not stretch (paper, cardboard, most cloth at the scale
// of a photo). The analytical start is the pointwise isometric solution of Bartoli, Gérard,
// Chadebecq, Collins and Pizarro, "Shape-from-Template", TPAMI 2015, integrated over the mesh
// (isometric_sft.h); the energy keeps the template's edge lengths, as the refinement of
// Brunet, Malti, Bartoli, Collins, "Monocular template-based 3D surface reconstruction:
// convex inextensible and nonconvex isometric methods", CVIU 2014.
#include "sft/deformation_model.h"

namespace defrecon {
namespace {

class IsometricModel : public DeformationModel {
 public:
  DeformationKind kind() const override { return DeformationKind::kIsometric; }
  void AddEnergy(const SftInput& input, const RefineOptions& options,
                 std::vector<Eigen::Vector3d>& x, std::vector<double>&, double num_observations,
                 ceres::Problem& problem) const override {
    AddEdgeStrainEnergy(input.templ, x, options.isometry_weight, num_observations, problem);
  }
};

}  // namespace

std::unique_ptr<DeformationModel> MakeIsometricModel() {
  return std::make_unique<IsometricModel>();
}

}  // namespace defrecon
