#include "sft/deformation_model.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <complex>
#include <cstdio>
#include <random>

#include "testing.h"

namespace defrecon {
namespace {

// The analytical cases of each model: a 200 x 150 mm sheet deformed in its plane (the model's
// own deformation: a stretch, a conformal map, none), then rolled about an axis along v and
// posed in front of a 1000 px camera. Truth and warp are exact; observations have noise.
const Eigen::Matrix3d kRotation =
    (Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, 0.1).normalized())).toRotationMatrix();
const Eigen::Vector3d kTranslation(-40, 25, 480);
const Eigen::Vector2d kCentre(100, 75);

struct PlaneMap {  // p -> q in the sheet's plane, with dq/dp
  std::function<Eigen::Vector2d(const Eigen::Vector2d&)> map;
  std::function<Eigen::Matrix2d(const Eigen::Vector2d&)> jacobian;
};

PlaneMap Stretch(double sx, double sy) {
  const Eigen::Matrix2d S = Eigen::Vector2d(sx, sy).asDiagonal();
  return {[S](const Eigen::Vector2d& p) { return Eigen::Vector2d(kCentre + S * (p - kCentre)); },
          [S](const Eigen::Vector2d&) { return S; }};
}

// f(z) = z + k z^2 about the centre: |f'| = |1 + 2 k z| within 1 +- `change` over the sheet.
PlaneMap Conformal(double change) {
  const double k = change / (2 * kCentre.norm());
  const auto z = [](const Eigen::Vector2d& p) {
    return std::complex<double>(p.x() - kCentre.x(), p.y() - kCentre.y());
  };
  return {[=](const Eigen::Vector2d& p) {
            const std::complex<double> f = z(p) + k * z(p) * z(p);
            return Eigen::Vector2d(kCentre.x() + f.real(), kCentre.y() + f.imag());
          },
          [=](const Eigen::Vector2d& p) {
            const std::complex<double> d = 1.0 + 2.0 * k * z(p);
            Eigen::Matrix2d J;
            J << d.real(), -d.imag(), d.imag(), d.real();
            return J;
          }};
}

struct Case {
  TriMesh mesh = MakeGridMesh(200, 150, 10);
  std::vector<Eigen::Matrix2d> metric;
  std::vector<Eigen::Vector3d> truth;
  std::vector<MeshObservation> observations;
  Eigen::Matrix3d K;
  std::function<WarpSample(const Eigen::Vector2d&)> warp;
  SftInput Input() const { return {mesh, metric, warp, observations, K, 8}; }
};

// The plane map, then a roll of radius `radius` (0: flat), then the pose.
Case MakeCase(const PlaneMap& plane, double radius, double noise_px) {
  Case c;
  c.metric = VertexMetrics(c.mesh, {});
  c.K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
  const auto point = [=](const Eigen::Vector2d& p) {
    const Eigen::Vector2d q = plane.map(p);
    Eigen::Vector3d local(q.x() - 100, q.y() - 75, 0);
    if (radius > 0) {
      const double a = (q.x() - 100) / radius;
      local = {radius * std::sin(a), q.y() - 75, radius * (1 - std::cos(a))};
    }
    return Eigen::Vector3d(kRotation * local + kTranslation);
  };
  const auto jacobian = [=](const Eigen::Vector2d& p) {
    const Eigen::Vector2d q = plane.map(p);
    Eigen::Matrix<double, 3, 2> local;
    local << 1, 0, 0, 1, 0, 0;
    if (radius > 0) {
      const double a = (q.x() - 100) / radius;
      local << std::cos(a), 0, 0, 1, std::sin(a), 0;
    }
    return Eigen::Matrix<double, 3, 2>(kRotation * local * plane.jacobian(p));
  };
  c.warp = [=](const Eigen::Vector2d& p) {
    const Eigen::Vector3d X = point(p);
    Eigen::Matrix<double, 2, 3> dproj;
    dproj << 1 / X.z(), 0, -X.x() / (X.z() * X.z()), 0, 1 / X.z(), -X.y() / (X.z() * X.z());
    WarpSample w;
    w.eta = X.head<2>() / X.z();
    w.jacobian = dproj * jacobian(p);
    return w;
  };
  for (const auto& uv : c.mesh.uv) c.truth.push_back(point(uv.cast<double>()));
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> face(0, static_cast<int>(c.mesh.NumFaces()) - 1);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> noise(0, noise_px);
  for (int k = 0; k < 800; ++k) {
    MeshObservation o;
    o.face = face(rng);
    double a = unit(rng), b = unit(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    o.barycentric = {1 - a - b, a, b};
    const Eigen::Vector3d x = c.K * PointOn(c.mesh, c.truth, o);
    o.pixel = x.head<2>() / x.z() + Eigen::Vector2d(noise(rng), noise(rng));
    c.observations.push_back(o);
  }
  return c;
}

double Diagonal() { return std::hypot(200.0, 150.0); }

// RMSE in % of the diagonal, as reconstructed and after the best scaling about the camera
// centre (what one photo can see of a stretched surface).
struct Error {
  double as_is = 0, scale_aligned = 0;
};
Error Percent(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& truth) {
  double xy = 0, xx = 0;
  for (size_t i = 0; i < x.size(); ++i) xy += x[i].dot(truth[i]), xx += x[i].squaredNorm();
  const double s = xy / xx;
  double e = 0, es = 0;
  for (size_t i = 0; i < x.size(); ++i)
    e += (x[i] - truth[i]).squaredNorm(), es += (s * x[i] - truth[i]).squaredNorm();
  return {100 * std::sqrt(e / x.size()) / Diagonal(), 100 * std::sqrt(es / x.size()) / Diagonal()};
}

Error Reconstruct(const Case& c, const Deformation& d, RefineReport* report = nullptr) {
  const auto model = MakeDeformationModel(d);
  std::string reason;
  const AnalyticShape start = model->Start(c.Input(), &reason);
  EXPECT_FALSE(start.vertices.empty()) << reason;
  if (start.vertices.empty()) return {1e9, 1e9};
  RefineReport r;
  const auto x = model->Refine(c.Input(), start.vertices, RefineOptions(), &r);
  if (report) *report = r;
  return Percent(x, c.truth);
}

const Deformation kIsometric{DeformationKind::kIsometric, std::nullopt};
const Deformation kExtensible{DeformationKind::kExtensible, 20.0};
const Deformation kConformal{DeformationKind::kConformal, std::nullopt};
const Deformation kRelief{DeformationKind::kRelief, std::nullopt};
const Deformation kRigid{DeformationKind::kRigid, std::nullopt};

TEST(DeformationModel, EveryKindIsRegisteredAndParametersAreChecked) {
  for (const Deformation& d : {kIsometric, kExtensible, kConformal, kRelief, kRigid})
    EXPECT_EQ(MakeDeformationModel(d)->kind(), d.kind);
  testing::ExpectError(
      [] {
        MakeDeformationModel({DeformationKind::kExtensible, std::nullopt});
      },
      "stiffness: required");
  testing::ExpectError(
      [] {
        MakeDeformationModel({DeformationKind::kRigid, 3.0});
      },
      "stiffness: only for");
  testing::ExpectError(
      [] {
        MakeDeformationModel({DeformationKind::kRelief, 3.0});
      },
      "stiffness: only for");
}

// The isometric model cannot follow an anisotropic stretch; the extensible one can, up to
// the global scale no single photo shows.
TEST(DeformationModel, ExtensibleFollowsAnAnisotropicStretch) {
  const Case c = MakeCase(Stretch(1.07, 1.03), 110, 0.5);
  const Error iso = Reconstruct(c, kIsometric), ext = Reconstruct(c, kExtensible);
  std::printf(
      "stretch 7%% x 3%%, rolled: isometric %.2f%% (scale-aligned %.2f%%), extensible "
      "%.2f%% (%.2f%%)\n",
      iso.as_is, iso.scale_aligned, ext.as_is, ext.scale_aligned);
  EXPECT_LT(ext.scale_aligned, 0.5 * iso.scale_aligned);
  EXPECT_LT(ext.scale_aligned, 0.5);
}

// An unstretched sheet stays as good with the extensible model as with the isometric one.
TEST(DeformationModel, ExtensibleIsAsGoodAsIsometricWithoutStretch) {
  const Case c = MakeCase(Stretch(1, 1), 110, 0.5);
  const Error iso = Reconstruct(c, kIsometric), ext = Reconstruct(c, kExtensible);
  EXPECT_LT(ext.scale_aligned, iso.scale_aligned + 0.2);
  EXPECT_LT(ext.as_is, 1.0);
}

TEST(DeformationModel, ConformalFollowsLocalScaleChanges) {
  const Case c = MakeCase(Conformal(0.05), 110, 0.5);
  const Error iso = Reconstruct(c, kIsometric), con = Reconstruct(c, kConformal);
  // The start alone: the integrated gradients at the template's area.
  const AnalyticShape start = MakeConformalModel()->Start(c.Input(), nullptr);
  const Error analytic = Percent(start.vertices, c.truth);
  std::printf(
      "conformal 5%%, rolled: isometric %.2f%% (scale-aligned %.2f%%), conformal start "
      "%.2f%% (%.2f%%), refined %.2f%% (%.2f%%)\n",
      iso.as_is, iso.scale_aligned, analytic.as_is, analytic.scale_aligned, con.as_is,
      con.scale_aligned);
  EXPECT_LT(analytic.scale_aligned, 1.0);
  EXPECT_LT(con.scale_aligned, 0.7);  // the start is exact-warp, the refinement sees noise
  EXPECT_LT(con.scale_aligned, iso.scale_aligned);
}

TEST(DeformationModel, RigidRecoversThePoseFromNoisyMatches) {
  const Case c = MakeCase(Stretch(1, 1), 0, 1.0);
  RefineReport report;
  const Error e = Reconstruct(c, kRigid, &report);
  std::printf("rigid: %.3f%% of the diagonal, reprojection %.2f px\n", e.as_is,
              report.reprojection_rms_px);
  EXPECT_LT(e.as_is, 0.1);
  EXPECT_LT(report.isometry_rms, 1e-9);  // the template's shape, moved
  EXPECT_LT(report.reprojection_rms_px, 1.5);
}

// A deformed sheet is not what a rigid model can explain: the pose is the best compromise,
// far off, and says so in its reprojection.
TEST(DeformationModel, RigidCannotFollowABend) {
  const Case c = MakeCase(Stretch(1, 1), 90, 0.5);
  RefineReport report;
  Reconstruct(c, kRigid, &report);
  EXPECT_GT(report.reprojection_rms_px, 5);
}

}  // namespace
}  // namespace defrecon
