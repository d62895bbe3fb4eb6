#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "meshing/flattening.h"
#include "meshing/rigid_alignment.h"
#include "meshing/surface_entry.h"
#include "meshing/surface_meshing.h"
#include "option_checks.h"
#include "testing.h"
#include "util/error.h"

namespace defrecon {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Points uniform by area on a spherical cap of radius r and half-angle `half_angle`, apex
// towards +z, centre at (0, 0, -r) so the apex is the origin.
std::vector<Eigen::Vector3f> SphericalCap(double r, double half_angle, int n, double noise,
                                          unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0, 1);
  std::normal_distribution<double> gauss(0, noise > 0 ? noise : 1);
  std::vector<Eigen::Vector3f> out;
  const double min_cos = std::cos(half_angle);
  for (int i = 0; i < n; ++i) {
    const double z = 1 - u01(rng) * (1 - min_cos), phi = 2 * kPi * u01(rng);
    const double s = std::sqrt(1 - z * z);
    const double radius = r + (noise > 0 ? gauss(rng) : 0.0);
    out.emplace_back(radius * s * std::cos(phi), radius * s * std::sin(phi), radius * z - r);
  }
  return out;
}

// A bump on a 200 x 150 mm sheet: z = 25 exp(-(x^2 + y^2) / 60^2) + 8 sin(x / 40).
double Bump(double x, double y) {
  return 25 * std::exp(-(x * x + y * y) / 3600.0) + 8 * std::sin(x / 40.0);
}

std::vector<Eigen::Vector3f> Heightfield(int n, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-100, 100), uy(-75, 75);
  std::normal_distribution<double> gauss(0, noise > 0 ? noise : 1);
  std::vector<Eigen::Vector3f> out;
  for (int i = 0; i < n; ++i) {
    const double x = ux(rng), y = uy(rng);
    out.emplace_back(x, y, Bump(x, y) + (noise > 0 ? gauss(rng) : 0.0));
  }
  return out;
}

TEST(FaceMetrics, EqualsJtJOfALinearMap) {
  // T = M (u, v) for a known 3x2 M: every face has G = M^T M.
  Eigen::Matrix<double, 3, 2> m;
  m << 1.5, 0.2, -0.3, 0.8, 0.4, 1.1;
  TriMesh mesh = MakeGridMesh(30, 20, 5);
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    mesh.vertices[i] = (m * mesh.uv[i].cast<double>()).cast<float>();
  const Eigen::Matrix2d g = m.transpose() * m;
  for (const Eigen::Vector3f& f : FaceMetrics(mesh)) {
    EXPECT_NEAR(f[0], g(0, 0), 1e-4);
    EXPECT_NEAR(f[1], g(0, 1), 1e-4);
    EXPECT_NEAR(f[2], g(1, 1), 1e-4);
  }
}

TEST(MeasureFlattening, ZeroForAnIsometryAndKnownForAStretch) {
  TriMesh mesh = MakeGridMesh(40, 30, 5);
  FlatteningDistortion d = MeasureFlattening(mesh);
  EXPECT_NEAR(d.mean_angle_deg, 0, 1e-3);
  EXPECT_NEAR(d.mean_area, 0, 1e-5);
  EXPECT_NEAR(d.area_ratio, 1, 1e-5);
  for (auto& p : mesh.uv) p.x() *= 2;  // doubles every area: |log 2| per face
  d = MeasureFlattening(mesh);
  EXPECT_NEAR(d.area_ratio, 2, 1e-5);
  EXPECT_NEAR(d.mean_area, std::log(2.0), 1e-5);
  EXPECT_GT(d.mean_angle_deg, 5);
}

TEST(ClosestPointsOnMesh, RecoversPointsOffsetAlongTheNormal) {
  const TriMesh mesh = MakeGridMesh(50, 40, 5);  // the plane z = 0
  std::vector<Eigen::Vector3f> queries = {
      {12.3f, 7.7f, 2.5f}, {40.1f, 33.3f, -1.0f}, {-5.f, 10.f, 0.f}};
  const auto closest = ClosestPointsOnMesh(mesh, queries);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(closest[i].distance, std::abs(queries[i].z()), 1e-4);
    const Eigen::Vector3i& f = mesh.faces[closest[i].location.face];
    const Eigen::Vector3f& w = closest[i].location.barycentric;
    const Eigen::Vector3f p =
        w[0] * mesh.vertices[f[0]] + w[1] * mesh.vertices[f[1]] + w[2] * mesh.vertices[f[2]];
    EXPECT_NEAR((p - Eigen::Vector3f(queries[i].x(), queries[i].y(), 0)).norm(), 0, 1e-4);
    EXPECT_NEAR(w.sum(), 1, 1e-5);
  }
  EXPECT_NEAR(closest[2].distance, 5, 1e-4);  // outside: the nearest border point (0, 10, 0)
}

TEST(ReconstructDiskSurface, SphericalCapAreaShapeAndConformalFlattening) {
  const double r = 100, half_angle = 50 * kPi / 180;
  const auto points = SphericalCap(r, half_angle, 4000, 0.1, 7);
  SurfaceOptions o;
  o.target_vertices = 400;
  SurfaceStats stats;
  TriMesh mesh = ReconstructDiskSurface(points, o, "cap", &stats);
  EXPECT_NEAR(static_cast<double>(mesh.NumVertices()), 400, 80);
  double sq = 0;
  for (const auto& v : mesh.vertices) {
    const double e = (v.cast<double>() - Eigen::Vector3d(0, 0, -r)).norm() - r;
    sq += e * e;
  }
  const double rmse = std::sqrt(sq / static_cast<double>(mesh.NumVertices()));
  EXPECT_LT(rmse, 0.002 * r) << rmse;
  // The mesh stops short of the sampled border by up to about one point spacing.
  const double true_area = 2 * kPi * r * r * (1 - std::cos(half_angle));
  EXPECT_NEAR(stats.area / true_area, 1.0, 0.05) << stats.area << " vs " << true_area;
  EXPECT_GT(stats.points_on_surface, 0.95);

  FlattenConformal(&mesh, "cap");
  const FlatteningDistortion d = MeasureFlattening(mesh);
  EXPECT_NEAR(d.area_ratio, 1.0, 1e-4);
  // A sphere has no isometric flattening: the angles survive, the areas cannot all.
  EXPECT_LT(d.mean_angle_deg, 3.0) << d.mean_angle_deg;
  EXPECT_GT(d.mean_area, 0.02) << d.mean_area;
  // Faces keep one orientation in P, mirrored against T's winding (which faces +z, the
  // cameras): P's (u, v) axes read like an image's, as on a developable sheet.
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector2f a = mesh.uv[f[1]] - mesh.uv[f[0]], b = mesh.uv[f[2]] - mesh.uv[f[0]];
    EXPECT_LT(a.x() * b.y() - a.y() * b.x(), 0);
  }
}

TEST(ReconstructDiskSurface, NoisyHeightfieldWithinOnePercentOfItsExtent) {
  const auto points = Heightfield(3000, 0.5, 11);
  SurfaceOptions o;
  o.target_vertices = 500;
  SurfaceStats stats;
  const TriMesh mesh = ReconstructDiskSurface(points, o, "heightfield", &stats);
  double sq = 0;
  for (const auto& v : mesh.vertices) sq += std::pow(v.z() - Bump(v.x(), v.y()), 2);
  const double rmse = std::sqrt(sq / static_cast<double>(mesh.NumVertices()));
  EXPECT_LT(rmse, 0.01 * 200) << rmse;
  EXPECT_LT(rmse, 0.5) << "smoothing should beat the 0.5 mm point noise";
  // Normals towards +z.
  double nz = 0;
  for (const Eigen::Vector3i& f : mesh.faces)
    nz += (mesh.vertices[f[1]] - mesh.vertices[f[0]])
              .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]])
              .z();
  EXPECT_GT(nz, 0);
  // Faces in canonical order, whatever order the remeshing left them in memory: each from its
  // smallest vertex, sorted.
  for (size_t i = 0; i < mesh.faces.size(); ++i) {
    const Eigen::Vector3i& f = mesh.faces[i];
    EXPECT_TRUE(f[0] < f[1] && f[0] < f[2]) << i;
    if (i > 0) {
      const Eigen::Vector3i& p = mesh.faces[i - 1];
      EXPECT_TRUE(std::lexicographical_compare(p.data(), p.data() + 3, f.data(), f.data() + 3))
          << i;
    }
  }
}

TEST(ReconstructDiskSurface, StrayPointsLeaveNoSpikesThatDistortTheFlattening) {
  // Clusters of points 12 mm off the surface, as a reconstruction keeps a few stray ones.
  auto points = Heightfield(3000, 0.3, 12);
  std::mt19937 rng(3);
  std::normal_distribution<double> jitter(0, 1.0);
  for (const Eigen::Vector2d& c :
       {Eigen::Vector2d(-40, 20), Eigen::Vector2d(30, -30), Eigen::Vector2d(60, 40)})
    for (int k = 0; k < 12; ++k) {
      const double x = c.x() + jitter(rng), y = c.y() + jitter(rng);
      points.emplace_back(x, y, Bump(x, y) + 12);
    }
  auto run = [&](double spike_factor, SurfaceStats* stats) {
    SurfaceOptions o;
    o.target_vertices = 500;
    o.spike_factor = spike_factor;
    TriMesh mesh = ReconstructDiskSurface(points, o, "heightfield", stats);
    FlattenConformal(&mesh, "heightfield");
    double worst = 0;
    for (const auto& v : mesh.vertices)
      worst = std::max(worst, std::abs(v.z() - Bump(v.x(), v.y())));
    return std::make_pair(worst, MeasureFlattening(mesh));
  };
  SurfaceStats kept_stats, removed_stats;
  const auto [kept_worst, kept] = run(0, &kept_stats);
  const auto [removed_worst, removed] = run(6, &removed_stats);
  std::printf(
      "stray clusters: worst height error %.2f -> %.2f mm, LSCM mean |log area| %.4f -> "
      "%.4f, max angle %.1f -> %.1f deg (%d spikes moved)\n",
      kept_worst, removed_worst, kept.mean_area, removed.mean_area, kept.max_angle_deg,
      removed.max_angle_deg, removed_stats.spikes_removed);
  EXPECT_EQ(kept_stats.spikes_removed, 0);
  EXPECT_GT(removed_stats.spikes_removed, 0);
  EXPECT_LT(removed_worst, 0.5 * kept_worst);
  EXPECT_LT(removed.mean_area, kept.mean_area);
}

TEST(ReconstructDiskSurface, FailsOnTooFewOrScatteredPoints) {
  SurfaceOptions o;
  try {
    ReconstructDiskSurface(Heightfield(20, 0, 1), o, "few", nullptr);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("few"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("at least 50"), std::string::npos) << e.what();
  }
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-100, 100);
  std::vector<Eigen::Vector3f> cloud;
  for (int i = 0; i < 1500; ++i) cloud.emplace_back(u(rng), u(rng), u(rng));
  testing::ExpectError([&] { ReconstructDiskSurface(cloud, o, "cloud", nullptr); }, "cloud");
}

TEST(MakeSurfaceEntry, LocatesFeaturesAndStoresTheMetric) {
  const auto points = Heightfield(2500, 0.2, 5);
  Features features;
  features.keypoints.resize(points.size());
  features.descriptors =
      Descriptors::Zero(static_cast<Eigen::Index>(points.size()), kDescriptorDim);
  for (size_t i = 0; i < points.size(); ++i) {
    features.keypoints[i].scale = 1.0f + static_cast<float>(i);
    features.descriptors(static_cast<Eigen::Index>(i), 0) = static_cast<uint8_t>(i % 251);
  }
  ObjectRecord record;
  record.name = "bump";
  record.kind = ObjectKind::kNonDevelopable;
  SurfaceEntryStats stats;
  const ObjectEntry e =
      MakeSurfaceEntry(record, points, features, SurfaceOptions(), 2.0, "bump", &stats);
  EXPECT_EQ(e.face_metric.size(), e.mesh.NumFaces());
  EXPECT_GT(stats.features_located, 0.95 * points.size());
  EXPECT_EQ(e.features.size(), stats.features_located);
  EXPECT_LT(stats.flattening.mean_angle_deg, 3.0);
  size_t near = 0;
  for (size_t i = 0; i < e.features.size(); ++i) {
    const Eigen::Vector3i& f = e.mesh.faces[e.features.locations[i].face];
    const Eigen::Vector3f& w = e.features.locations[i].barycentric;
    const Eigen::Vector3f p =
        w[0] * e.mesh.vertices[f[0]] + w[1] * e.mesh.vertices[f[1]] + w[2] * e.mesh.vertices[f[2]];
    EXPECT_LT((p - e.features.points[i]).norm(), 1e-3);
    // Each kept feature keeps its own descriptor and scale.
    const auto source = static_cast<size_t>(std::lround(e.features.keypoints[i].scale - 1.0f));
    EXPECT_EQ(e.features.descriptors(static_cast<Eigen::Index>(i), 0), source % 251);
    const double distance = (points[source] - e.features.points[i]).norm();
    EXPECT_LE(distance, 2.0 * stats.surface.mean_edge + 1e-3);
    near += distance < 1.0;
  }
  // Off the surface by the 0.2 mm noise, except where the mesh stops short of the border.
  EXPECT_GT(near, 0.9 * e.features.size());
}

TEST(AlignRigidIcp, RecoversAKnownMotionOfAHeightfield) {
  std::vector<Eigen::Vector3d> target;
  for (double x = -100; x <= 100; x += 2)
    for (double y = -75; y <= 75; y += 2) target.emplace_back(x, y, Bump(x, y));
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(2.0, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(40, -20, 300);
  std::vector<Eigen::Vector3d> source;
  for (const auto& p : Heightfield(400, 0, 9)) source.push_back(r * p.cast<double>() + t);
  const RigidAlignment a = AlignRigidIcp(source, target);
  EXPECT_LT(a.rmse, 1.0);  // half the sample spacing at most
  double worst = 0;
  for (const auto& p : source) {
    const Eigen::Vector3d back = r.transpose() * (p - t);
    worst = std::max(worst, (a.Apply(p) - back).norm());
  }
  // ICP may slide a little along the gently curved surface, never into a flipped start.
  EXPECT_LT(worst, 10.0) << "the motion found differs from the true one";
  // The alignment cannot hide a shape error: a taller bump stays far from the surface.
  std::vector<Eigen::Vector3d> other;
  for (const auto& p : Heightfield(400, 0, 9))
    other.push_back(r * Eigen::Vector3d(p.x(), p.y(), 1.6 * p.z()) + t);
  EXPECT_GT(AlignRigidIcp(other, target).rmse, 3.0);
}

TEST(SurfaceOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  using O = SurfaceOptions;
  ExpectRefused<O>("target_vertices", [](O& o) { o.target_vertices = 3; });
  ExpectRefused<O>("min_points", [](O& o) { o.min_points = 2; });
  ExpectRefused<O>("smoothing_neighbours", [](O& o) { o.smoothing_neighbours = -1; });
  ExpectRefused<O>("outlier_percent", [](O& o) { o.outlier_percent = 100; });
  ExpectRefused<O>("max_edge_factor", [](O& o) { o.max_edge_factor = 0; });
  ExpectRefused<O>("min_angle_deg", [](O& o) { o.min_angle_deg = 61; });
  ExpectRefused<O>("remesh_iterations", [](O& o) { o.remesh_iterations = -1; });
  ExpectRefused<O>("spike_factor", [](O& o) { o.spike_factor = -1; });
  ExpectRefused<O>("min_points_on_surface", [](O& o) { o.min_points_on_surface = 2; });
  ExpectRefused<EntryOptions>("target_vertices", [](EntryOptions& o) { o.target_vertices = 0; });
  ExpectRefused<EntryOptions>("spacing_mm", [](EntryOptions& o) { o.spacing_mm = -1; });
  ExpectRefused<EntryOptions>("spike_factor", [](EntryOptions& o) { o.surface.spike_factor = -1; });
  // EntryOptions' own vertex count is the one that counts, not surface.target_vertices.
  EntryOptions entry;
  entry.surface.target_vertices = 0;
  EXPECT_NO_THROW(entry.Check());
  O bad;
  bad.min_points = 0;
  EXPECT_THROW(ReconstructDiskSurface(std::vector<Eigen::Vector3f>(100), bad, "test", nullptr),
               Error);
}

}  // namespace
}  // namespace defrecon
