#include "sfm/sfm_template.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/imgproc.hpp>

#include "features/feature_file.h"
#include "geometry/mesh_io.h"
#include "sfm/colmap_database.h"
#include "sfm/colmap_runner.h"
#include "sfm/sparse_model.h"
#include "sfm/view_matching.h"
#include "util/error.h"
#include "util/files.h"
#include "util/option_check.h"
#include "util/progress.h"
#include "util/statistics.h"

namespace defrecon {

void SfmOptions::Check() const {
  if (colmap.empty()) Fail("SfmOptions", "colmap", "expected an executable name or path");
  CheckAtLeast("SfmOptions", "threads", threads, 0);
  matching.Check();
  CheckInRange("SfmOptions", "min_registered_fraction", min_registered_fraction, 0, 1);
  CheckAtLeast("SfmOptions", "min_points", min_points, 0);
  CheckPositive("SfmOptions", "max_point_error_px", max_point_error_px);
  CheckInRange("SfmOptions", "extent_trim", extent_trim, 0, 0.25);
  CheckInRange("SfmOptions", "extent_size_quantile", extent_size_quantile, 0.5, 1);
  sift.Check();
}
namespace {

std::vector<ColmapCamera> ViewCameras(const ObjectManifest& m, const std::vector<Features>& f,
                                      std::vector<int>* camera_of_view) {
  const std::string where = m.file.string();
  std::vector<ColmapCamera> cameras;
  std::map<std::pair<int, int>, int> by_size;
  for (size_t i = 0; i < f.size(); ++i) {
    const std::pair<int, int> size(f[i].image_width, f[i].image_height);
    if (m.camera) {
      if (size.first != m.camera->width || size.second != m.camera->height)
        Fail(where, "camera.width/height",
             std::to_string(m.camera->width) + "x" + std::to_string(m.camera->height) +
                 " differs from " + m.images[i] + " (" + std::to_string(size.first) + "x" +
                 std::to_string(size.second) + ")");
      if (cameras.empty())
        cameras.push_back(
            {m.camera->model, m.camera->width, m.camera->height, m.camera->params, true});
      camera_of_view->push_back(0);
      continue;
    }
    auto it = by_size.find(size);
    if (it == by_size.end()) {
      // DefaultCamera's focal length (geometry/camera.h), refined by the mapper; COLMAP's pixel
      // centres.
      const double focal = 1.2 * std::max(size.first, size.second);
      it = by_size.emplace(size, static_cast<int>(cameras.size())).first;
      cameras.push_back({"SIMPLE_RADIAL",
                         size.first,
                         size.second,
                         {focal, 0.5 * size.first, 0.5 * size.second, 0.0},
                         false});
    }
    camera_of_view->push_back(it->second);
  }
  return cameras;
}

// Counts the registered images of a binary model folder without converting it.
size_t NumRegisteredImages(const std::filesystem::path& model_dir) {
  std::ifstream in(model_dir / "images.bin", std::ios::binary);
  uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof(n));
  return in ? static_cast<size_t>(n) : 0;
}

// The range of `values` between the trim and 1 - trim quantiles, over 1 - 2 trim.
double TrimmedRange(std::vector<double>& values, double trim) {
  if (values.empty()) return 0.0;
  const size_t last = values.size() - 1;
  const size_t k = static_cast<size_t>(std::floor(trim * last));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  const double lo = values[k];
  std::nth_element(values.begin(), values.begin() + (last - k), values.end());
  return (values[last - k] - lo) / (1.0 - 2.0 * trim);
}

// The trimmed sides of the points (x, y) along the axes at `angle` from x.
Eigen::Vector2d TrimmedSides(const std::vector<Eigen::Vector2d>& plane, double angle, double trim) {
  const double c = std::cos(angle), s = std::sin(angle);
  std::vector<double> a(plane.size()), b(plane.size());
  for (size_t i = 0; i < plane.size(); ++i) {
    a[i] = c * plane[i].x() + s * plane[i].y();
    b[i] = -s * plane[i].x() + c * plane[i].y();
  }
  return {TrimmedRange(a, trim), TrimmedRange(b, trim)};
}

}  // namespace

double PrincipalExtent(const std::vector<Eigen::Vector3d>& points, Eigen::Matrix3d* rotation,
                       Eigen::Vector3d* centroid, double trim) {
  trim = std::clamp(trim, 0.0, 0.25);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  c /= static_cast<double>(std::max<size_t>(1, points.size()));
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Matrix3d r;  // eigenvalues ascend: the last is the longest axis
  r.row(0) = eig.eigenvectors().col(2).transpose();
  r.row(1) = eig.eigenvectors().col(1).transpose();
  r.row(2) = r.row(0).cross(r.row(1));
  // The in-plane axes of the covariance follow where the features are dense, not the object's
  // sides (a textured patch pulls them round), which would make the box too long. The
  // smallest rectangle around the points in that plane, measured between the same quantiles
  // as the extent, gives the sides. Around every point, a few stray ones turned it
  // (sfm_test's StrayPointsDoNotTurnTheBox: 6 degrees, the side 4.4% long), and the cushion
  // of hard set 9403 came out 0.31% small against the ring of cameras it was photographed
  // from (at 57967ea; 0.01% with this box alone).
  if (points.size() >= 3) {
    std::vector<Eigen::Vector2d> plane;
    for (const auto& p : points) plane.emplace_back(r.row(0).dot(p - c), r.row(1).dot(p - c));
    const auto area = [&](double a) { return TrimmedSides(plane, a, trim).prod(); };
    // Every degree of the quarter turn, then golden-section search around the best.
    double angle = 0, smallest = area(0);
    for (int d = 1; d < 90; ++d) {
      const double a = area(d * M_PI / 180);
      if (a < smallest) smallest = a, angle = d * M_PI / 180;
    }
    double lo = angle - M_PI / 180, hi = angle + M_PI / 180;
    const double g = (std::sqrt(5.0) - 1) / 2;
    while (hi - lo > 1e-5) {
      const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
      if (area(a) < area(b))
        hi = b;
      else
        lo = a;
    }
    angle = 0.5 * (lo + hi);
    const Eigen::Vector2d sides = TrimmedSides(plane, angle, trim);
    if (sides.y() > sides.x()) angle += M_PI / 2;  // the longer side first
    const Eigen::RowVector3d a = std::cos(angle) * r.row(0) + std::sin(angle) * r.row(1);
    const Eigen::RowVector3d b = -std::sin(angle) * r.row(0) + std::cos(angle) * r.row(1);
    r.row(0) = a;
    r.row(1) = b;
  }
  if (rotation) *rotation = r;
  if (centroid) *centroid = c;
  if (points.empty()) return 0.0;
  double longest = 0;
  std::vector<double> along(points.size());
  for (int axis = 0; axis < 3; ++axis) {
    for (size_t i = 0; i < points.size(); ++i) along[i] = r.row(axis).dot(points[i] - c);
    longest = std::max(longest, TrimmedRange(along, trim));
  }
  return longest;
}

Eigen::Matrix<uint8_t, 1, kDescriptorDim> AverageRootSift(
    const std::vector<Eigen::Matrix<uint8_t, 1, kDescriptorDim>>& descriptors) {
  Eigen::Matrix<double, 1, kDescriptorDim> mean = Eigen::Matrix<double, 1, kDescriptorDim>::Zero();
  for (const auto& d : descriptors) mean += d.cast<double>();
  const double norm = mean.norm();
  Eigen::Matrix<uint8_t, 1, kDescriptorDim> out;
  for (int i = 0; i < kDescriptorDim; ++i) {
    const double v = norm > 0 ? 512.0 * mean[i] / norm : 0.0;
    out[i] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
  }
  return out;
}

SfmTemplate BuildSfmTemplate(const ObjectManifest& m, const SfmOptions& o,
                             const std::filesystem::path& colmap_dir) {
  o.Check();
  const std::string where = m.file.string();
  const std::filesystem::path colmap = FindColmap(o.colmap, where);
  SfmTemplate out;
  out.views = static_cast<int>(m.images.size());
  const int threads = o.threads > 0 ? o.threads : tbb::this_task_arena::max_concurrency();

  Stopwatch clock;
  std::vector<Features> features(m.images.size());
  tbb::parallel_for(size_t{0}, m.images.size(), [&](size_t i) {
    features[i] = ExtractFeaturesFromFile(m.ImagePath(i), o.sift);
  });
  std::vector<int> camera_of_view;
  const std::vector<ColmapCamera> cameras = ViewCameras(m, features, &camera_of_view);
  std::vector<ColmapView> views(m.images.size());
  for (size_t i = 0; i < views.size(); ++i)
    views[i] = {m.images[i], camera_of_view[i], features[i]};
  out.features_ms = clock.Ms();
  clock = Stopwatch();
  const auto database = colmap_dir / "database.db";
  WriteColmapDatabase(database, cameras, views, MatchViewsExhaustively(features, o.matching));

  const auto log = colmap_dir / "colmap.log";
  const std::string n = std::to_string(threads);
  // Verification only: the matches are in the database.
  RunColmap(colmap, "exhaustive_matcher",
            {"--database_path", database.string(), "--SiftMatching.use_gpu", "0",
             "--SiftMatching.num_threads", n},
            log, where);
  out.matching_ms = clock.Ms();
  clock = Stopwatch();
  const auto sparse = colmap_dir / "sparse";
  std::filesystem::create_directories(sparse);
  std::vector<std::string> mapper = {
      "--database_path", database.string(), "--image_path",         m.folder.string(),
      "--output_path",   sparse.string(),   "--Mapper.num_threads", n};
  if (m.camera) {
    // A calibrated camera stays as given.
    for (const char* key : {"--Mapper.ba_refine_focal_length", "--Mapper.ba_refine_extra_params",
                            "--Mapper.ba_refine_principal_point"})
      mapper.insert(mapper.end(), {key, "0"});
  }
  RunColmap(colmap, "mapper", mapper, log, where);
  out.mapping_ms = clock.Ms();

  // The mapper may split the views into several models; the largest is the object.
  std::filesystem::path best;
  size_t best_images = 0;
  for (const auto& entry : std::filesystem::directory_iterator(sparse)) {
    const size_t count = NumRegisteredImages(entry.path());
    if (count > best_images) {
      best_images = count;
      best = entry.path();
    }
  }
  const size_t needed = std::max<size_t>(
      3, static_cast<size_t>(std::ceil(o.min_registered_fraction * m.images.size())));
  if (best_images < needed)
    Fail(where, "images",
         "COLMAP registered " + std::to_string(best_images) + " of " +
             std::to_string(m.images.size()) + " views in its largest model, at least " +
             std::to_string(needed) + " needed (views need more overlap or texture); " +
             log.string() + " ends:" + TailOfFile(log, 6));
  const auto text_model = colmap_dir / "sparse_txt";
  std::filesystem::create_directories(text_model);
  RunColmap(
      colmap, "model_converter",
      {"--input_path", best.string(), "--output_path", text_model.string(), "--output_type", "TXT"},
      log, where);
  const SparseModel model = ReadSparseModelText(text_model);
  for (const auto& [id, image] : model.images) out.registered.push_back(image.name);
  out.mean_reprojection_error_px = model.MeanReprojectionError();
  out.observations = model.NumObservations();

  // Points that reproject well, then without the far outliers that would inflate the extent.
  std::vector<const SparsePoint*> kept;
  for (const SparsePoint& p : model.points)
    if (p.error_px <= o.max_point_error_px && p.track.size() >= 2) kept.push_back(&p);
  if (!kept.empty()) {
    std::vector<double> coords[3];
    for (const SparsePoint* p : kept)
      for (int k = 0; k < 3; ++k) coords[k].push_back(p->position[k]);
    const Eigen::Vector3d median(Median(coords[0]), Median(coords[1]), Median(coords[2]));
    std::vector<double> distance;
    for (const SparsePoint* p : kept) distance.push_back((p->position - median).norm());
    const double limit = 4.0 * Median(distance);
    std::vector<const SparsePoint*> inliers;
    for (size_t i = 0; i < kept.size(); ++i)
      if (distance[i] <= limit) inliers.push_back(kept[i]);
    kept.swap(inliers);
  }
  if (static_cast<int>(kept.size()) < o.min_points)
    Fail(where, "images",
         "COLMAP triangulated " + std::to_string(kept.size()) + " usable points (at least " +
             std::to_string(o.min_points) + " needed for a surface)");

  // Each point's feature size in model units (the median over its track: what the template's
  // keypoint scale is, in mm) and orientation (that of the first view seeing it in front).
  // Image id -> view index: WriteColmapDatabase gave view i the id i + 1.
  std::vector<double> size(kept.size());
  std::vector<float> orientation(kept.size(), 0.0f);
  for (size_t i = 0; i < kept.size(); ++i) {
    std::vector<double> sizes;
    for (const TrackElement& t : kept[i]->track) {
      const size_t view = static_cast<size_t>(t.image_id - 1);
      if (view >= features.size() || t.point2d < 0 ||
          static_cast<size_t>(t.point2d) >= features[view].size())
        Fail(colmap_dir.string(), "points3D", "track refers to a feature that does not exist");
      const SparseImage& image = model.images.at(t.image_id);
      const double depth = image.ToCamera(kept[i]->position).z();
      const double focal = model.cameras.at(image.camera_id).FocalLength();
      const Keypoint& k = features[view].keypoints[static_cast<size_t>(t.point2d)];
      if (sizes.empty()) orientation[i] = k.orientation;
      if (depth > 0 && focal > 0) sizes.push_back(k.scale * depth / focal);
    }
    size[i] = Median(sizes);
  }
  const double coarsest = Quantile(size, o.extent_size_quantile);
  std::vector<Eigen::Vector3d> positions;
  for (size_t i = 0; i < kept.size(); ++i)
    if (size[i] <= coarsest) positions.push_back(kept[i]->position);
  const double extent = PrincipalExtent(positions, &out.rotation, &out.centroid, o.extent_trim);
  if (!(extent > 0)) Fail(where, "images", "the 3D points are degenerate (zero extent)");
  out.mm_per_model_unit = m.extent_mm / extent;
  // z towards the cameras, so the template faces the way it was photographed.
  Eigen::Vector3d towards_cameras = Eigen::Vector3d::Zero();
  for (const auto& [id, image] : model.images) towards_cameras += image.Centre() - out.centroid;
  if ((out.rotation * towards_cameras).z() < 0) {
    out.rotation.row(2) *= -1;
    out.rotation.row(1) *= -1;
  }

  out.features.image_width = 0;
  out.features.image_height = 0;
  out.features.descriptors.resize(static_cast<Eigen::Index>(kept.size()), kDescriptorDim);
  for (size_t i = 0; i < kept.size(); ++i) {
    const SparsePoint& p = *kept[i];
    std::vector<Eigen::Matrix<uint8_t, 1, kDescriptorDim>> observed;
    for (const TrackElement& t : p.track)
      observed.push_back(features[static_cast<size_t>(t.image_id - 1)].descriptors.row(t.point2d));
    out.features.descriptors.row(static_cast<Eigen::Index>(i)) = AverageRootSift(observed);
    Keypoint k;
    k.scale = static_cast<float>(size[i] * out.mm_per_model_unit);
    k.orientation = orientation[i];
    out.features.keypoints.push_back(k);
    out.points.push_back(
        (out.mm_per_model_unit * out.rotation * (p.position - out.centroid)).cast<float>());
  }
  return out;
}

namespace {

// Runs `build`; a failure while the file system of `work` is full is reported as that, asked
// before the failed temporary is removed (which frees the space again).
void NamingFullFileSystem(const std::filesystem::path& work, const std::string& where,
                          const std::function<void()>& build) {
  try {
    build();
  } catch (const Error& e) {
    const std::string full = FullFileSystem(work);
    if (!full.empty()) Fail(where, "", full + " (then: " + e.what() + ")");
    throw;
  }
}

}  // namespace

std::string BuildSfmTemplateFolder(const ObjectManifest& m, const SfmOptions& o,
                                   const std::string& recipe, const std::filesystem::path& dir,
                                   TemplateDescription t) {
  Stopwatch clock;
  SfmTemplate s;
  const auto build_into = [&](const std::filesystem::path& tmp) {
    std::filesystem::create_directories(tmp / "colmap");
    s = BuildSfmTemplate(m, o, tmp / "colmap");
    t.dir = tmp;
    t.texture_file.clear();
    t.points_file = "points.ply";
    Json rotation = Json::array();
    for (int r = 0; r < 3; ++r)
      rotation.push_back({s.rotation(r, 0), s.rotation(r, 1), s.rotation(r, 2)});
    t.extra = {{"recipe", recipe},
               {"views", s.views},
               {"registered_views", s.registered.size()},
               {"registered", s.registered},
               {"mean_reprojection_error_px", s.mean_reprojection_error_px},
               {"observations", s.observations},
               {"num_points", s.points.size()},
               {"mm_per_model_unit", s.mm_per_model_unit},
               {"model_centroid", {s.centroid.x(), s.centroid.y(), s.centroid.z()}},
               {"model_to_template_rotation", rotation},
               {"colmap_model", "colmap/sparse_txt"},
               {"features_ms", s.features_ms},
               {"matching_ms", s.matching_ms},
               {"mapping_ms", s.mapping_ms},
               {"time_ms", clock.Ms()}};
    WriteFeatureFile(tmp / t.features_file, s.features);
    TriMesh points;
    points.vertices = s.points;
    WritePly(tmp / t.points_file, points);
    WriteTemplateDescription(t);
  };
  ReplaceDirectory(dir, [&](const std::filesystem::path& tmp) {
    NamingFullFileSystem(dir.parent_path(), m.file.string(), [&] { build_into(tmp); });
  });
  char summary[160];
  std::snprintf(summary, sizeof(summary),
                "built, %zu of %d views registered, %zu points, mean reprojection error %.2f px",
                s.registered.size(), s.views, s.points.size(), s.mean_reprojection_error_px);
  return summary;
}

}  // namespace defrecon
