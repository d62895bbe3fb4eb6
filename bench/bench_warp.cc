// detect-warp cost per hypothesis on one core, against the feature-extraction floor of the
// same photo measured in the same run. Issue target: <= 15 ms per hypothesis with 2000 query
// features. Also: how rejection and fitting grow with the number of putative matches.
#include <tbb/global_control.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <map>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "bench_timing.h"
#include "features/sift_extractor.h"
#include "objects/manifest.h"
#include "objects/sheet_template.h"
#include "util/files.h"
#include "warp/detect.h"

using namespace defrecon;

int main() {
  cv::setNumThreads(1);
  const tbb::global_control one_core(tbb::global_control::max_allowed_parallelism, 1);
  const std::string data = std::string(DEFRECON_SOURCE_DIR) + "/sample_data/";
  const fs::path db_path = fs::temp_directory_path() / "defrecon-bench-warp.db";
  fs::remove(db_path);
  std::unique_ptr<PreparedObject> objects[2];
  {
    ObjectDatabase db(db_path, ObjectDatabase::Mode::kCreate);
    const char* names[] = {"graffiti", "box"};
    for (int i = 0; i < 2; ++i) {
      const ObjectManifest m = ReadManifest(data + "objects/" + names[i]);
      const SheetTemplate s = BuildSheetTemplate(ReadImage(m.ImagePath(0), false), m, {}, names[i]);
      db.PutObject(MakeSheetEntry(MakeObjectRecord(m), m.size_mm, s.features, s.px_per_mm, 0, 400,
                                  std::nullopt));
      const double build_ms =
          MedianMs(3, [&] { objects[i] = PrepareObject(db, db.GetObject(names[i]), {}); });
      std::printf("object %-9s %5zu template features, index built once in %.1f ms\n", names[i],
                  objects[i]->features.size(), build_ms);
    }
  }
  fs::remove(db_path);

  SiftOptions sift;
  sift.max_features = 2000;
  const cv::Mat photo = ReadImage(data + "real/graf3.png", false);
  Features features;
  const double extract_ms = MedianMs(3, [&] { features = ExtractFeatures(photo, sift); });
  const QueryFeatures query =
      PrepareQuery(features, DefaultCamera(features.image_width, features.image_height));
  std::printf("graf3.png: %zu query features, extraction (the floor) %.1f ms\n\n",
              query.features.size(), extract_ms);

  // The search budget against the putative matches it finds (graffiti), for the forest
  // detect-warp uses and for OpenCV's FLANN; "exact" is the share of the exhaustive search's
  // ratio-test matches found with the same template feature.
  const Descriptors& object = objects[0]->features.descriptors;
  const Descriptors& photo_desc = query.features.descriptors;
  MatchOptions exhaustive;
  exhaustive.trees = 1;
  exhaustive.checks = static_cast<int>(object.rows());
  exhaustive.leaf_size = static_cast<int>(object.rows());  // one leaf: every descriptor compared
  std::vector<FeatureMatch> exact;
  const double exact_ms =
      MedianMs(1, [&] { exact = DescriptorIndex(object, exhaustive).Match(photo_desc); });
  std::map<int, int> exact_of;
  for (const FeatureMatch& m : exact) exact_of[m.query] = m.object;
  std::printf("exhaustive search: %zu matches, %.1f ms\n", exact.size(), exact_ms);
  std::printf("%-7s %-8s %8s %8s %10s\n", "search", "checks", "putative", "exact", "match ms");
  for (const NeighbourSearch search : {NeighbourSearch::kForest, NeighbourSearch::kFlann}) {
    for (int checks : {16, 32, 64, 128, 256}) {
      MatchOptions mo;
      mo.search = search;
      mo.checks = checks;
      const DescriptorIndex index(object, mo);
      std::vector<FeatureMatch> found;
      const double ms = MedianMs(7, [&] { found = index.Match(photo_desc); });
      size_t same = 0;
      for (const FeatureMatch& m : found) {
        const auto it = exact_of.find(m.query);
        same += it != exact_of.end() && it->second == m.object;
      }
      std::printf("%-7s %-8d %8zu %8.3f %10.2f\n",
                  search == NeighbourSearch::kForest ? "forest" : "flann", checks, found.size(),
                  static_cast<double>(same) / exact.size(), ms);
    }
  }
  std::printf("\ntimes: CPU ms of one thread (median of 15)\n");
  std::printf("%-34s %8s %8s %8s %9s %8s\n", "hypothesis", "putative", "inliers", "match",
              "reject+fit", "total ms");
  const char* labels[] = {"graffiti in graf3 (true)", "box in graf3 (false)"};
  double worst = 0;
  for (int i = 0; i < 2; ++i) {
    Hypothesis h;
    h.name = objects[i]->record.name;
    WarpResult r;
    const double total = MedianMs(15, [&] { r = DetectWarp(*objects[i], query, h, {}); });
    const double match =
        MedianMs(15, [&] { objects[i]->index->Match(query.features.descriptors); });
    std::printf("%-34s %8d %8zu %8.2f %9.2f %8.2f  %s\n", labels[i], r.num_putative,
                r.inliers.size(), match, total - match, total, ToString(r.status).c_str());
    worst = std::max(worst, total);
  }
  std::printf("worst per hypothesis: %.2f ms (target <= 15 ms), %.2fx the extraction floor\n\n",
              worst, worst / extract_ms);

  // Growth with the number of putative matches: synthetic smooth warp, 50% outliers.
  std::printf("%-10s %10s %12s\n", "matches", "reject ms", "per match us");
  const TpsGrid grid = MakeTpsGrid({0, 0}, {400, 300}, 8);
  for (int n : {100, 250, 500, 1000, 2000}) {
    std::mt19937 rng(n);
    std::uniform_real_distribution<double> u(0, 400), v(0, 300), x(0, 1280), y(0, 720);
    std::normal_distribution<double> noise(0, 1);
    std::vector<Eigen::Vector2d> uv, px;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d p(u(rng), v(rng));
      uv.push_back(p);
      if (i % 2)
        px.emplace_back(x(rng), y(rng));
      else
        px.emplace_back(300 + 1.6 * p.x() + 40 * std::sin(p.x() / 80) + noise(rng),
                        150 + 1.5 * p.y() + 0.0005 * p.x() * p.x() + noise(rng));
    }
    const double ms = MedianMs(5, [&] { RejectOutliers(uv, px, grid, {}, {}); });
    std::printf("%-10d %10.2f %12.2f\n", n, ms, 1000 * ms / n);
  }
  return 0;
}
