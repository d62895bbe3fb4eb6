// Helpers of bench/bench_scale.sh (the batch-throughput benchmark at database scale):
//   scale_tools distractors OUT N     N developable object folders cut from the photos Debian
//                                     ships (DebianPhotos: never the sample or evaluation ones)
//   scale_tools sift-floor PHOTOS...  plain OpenCV SIFT (default options) over the photos in
//                                     this process: prints "sift_floor_ms <total>"
//   scale_tools resize IN OUT W H     a photo resized (the 2048 x 1536 query)
//   scale_tools synth-db SRC DST N    a database of N objects whose descriptors are drawn from
//                                     SRC's objects (with noise): the 10 000-object index of
//                                     the benchmark, without ingesting 10 000 photos
#include <algorithm>
#include <cstdio>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "objectdb/object_database.h"
#include "source_photos.h"
#include "util/files.h"
#include "util/json_io.h"
#include "util/progress.h"

using namespace defrecon;

namespace {

// A crop of 40-90% of a source photo, mirrored or not, rotated by a multiple of 90 degrees,
// scaled so its longer side is 700-1000 px: textured enough for most, and the few flat ones
// are refused by sfm-template, as a real object set has some.
int Distractors(const fs::path& out, int n) {
  std::vector<cv::Mat> sources;
  for (const fs::path& p : DebianPhotos(/*skip_eval_textures=*/true)) {
    cv::Mat m = cv::imread(p.string(), cv::IMREAD_COLOR);
    if (!m.empty() && std::min(m.cols, m.rows) >= 200) sources.push_back(m);
  }
  if (sources.empty()) {
    std::fprintf(stderr, "no source photos (install opencv-doc and python3-skimage)\n");
    return 1;
  }
  std::mt19937_64 rng(2026);
  const auto uniform = [&](double a, double b) {
    return a + (b - a) * ((rng() >> 11) * 0x1.0p-53);
  };
  for (int i = 0; i < n; ++i) {
    const cv::Mat& src = sources[i % sources.size()];
    const double f = uniform(0.4, 0.9);
    const int w = std::max(64, static_cast<int>(src.cols * f)),
              h = std::max(64, static_cast<int>(src.rows * f));
    const int x = static_cast<int>(uniform(0, src.cols - w)),
              y = static_cast<int>(uniform(0, src.rows - h));
    cv::Mat crop =
        src(cv::Rect(x, y, std::min(w, src.cols - x), std::min(h, src.rows - y))).clone();
    if (rng() % 2) cv::flip(crop, crop, 1);
    const int turns = static_cast<int>(rng() % 4);
    if (turns)
      cv::rotate(crop, crop,
                 turns == 1   ? cv::ROTATE_90_CLOCKWISE
                 : turns == 2 ? cv::ROTATE_180
                              : cv::ROTATE_90_COUNTERCLOCKWISE);
    const double scale = uniform(700, 1000) / std::max(crop.cols, crop.rows);
    cv::resize(crop, crop, cv::Size(), scale, scale, scale < 1 ? cv::INTER_AREA : cv::INTER_CUBIC);
    char name[32];
    std::snprintf(name, sizeof(name), "distractor-%04d", i);
    const fs::path dir = out / name;
    fs::create_directories(dir);
    cv::imwrite((dir / "photo.jpg").string(), crop, {cv::IMWRITE_JPEG_QUALITY, 90});
    const double px_per_mm = 4.0;
    WriteJsonFile(dir / "object.json",
                  {{"name", name},
                   {"kind", "developable"},
                   {"material", "paper"},
                   {"images", {"photo.jpg"}},
                   {"size_mm", {crop.cols / px_per_mm, crop.rows / px_per_mm}}});
  }
  std::printf("distractors %d in %s\n", n, out.c_str());
  return 0;
}

int SiftFloor(int argc, char** argv) {
  double total = 0;
  for (int i = 0; i < argc; ++i) {
    const Stopwatch clock;
    const cv::Mat image = cv::imread(argv[i], cv::IMREAD_GRAYSCALE);
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    cv::SIFT::create()->detectAndCompute(image, cv::noArray(), keypoints, descriptors);
    total += clock.Ms();
  }
  std::printf("sift_floor_ms %.1f\n", total);
  return 0;
}

int SynthDb(const fs::path& src_path, const fs::path& dst_path, int n) {
  const ObjectDatabase src(src_path, ObjectDatabase::Mode::kReadOnly);
  std::vector<Descriptors> pool;
  for (const ObjectRecord& r : src.ListObjects()) pool.push_back(src.LoadDescriptors(r.id));
  if (pool.empty()) return 1;
  fs::remove(dst_path);
  ObjectDatabase dst(dst_path, ObjectDatabase::Mode::kCreate);
  std::mt19937_64 rng(10000);
  std::normal_distribution<double> noise(0, 4);
  const TriMesh grid = MakeGridMesh(100, 100, 25);
  const int batch = 250;
  Progress progress("synth-db", static_cast<size_t>(n));
  for (int start = 0; start < n; start += batch) {
    std::vector<ObjectEntry> entries;
    for (int i = start; i < std::min(n, start + batch); ++i) {
      // Each synthetic object: 1000 descriptors of one or two source objects, jittered.
      const Descriptors& a = pool[rng() % pool.size()];
      const Descriptors& b = pool[rng() % pool.size()];
      ObjectEntry e;
      char name[32];
      std::snprintf(name, sizeof(name), "synthetic-%05d", i);
      e.record.name = name;
      e.record.kind = ObjectKind::kDevelopable;
      e.record.width_mm = e.record.height_mm = 100;
      e.record.manifest = "{}";
      e.mesh = grid;
      const int count = 1000;
      e.features.descriptors.resize(count, kDescriptorDim);
      for (int r = 0; r < count; ++r) {
        const Descriptors& from = (r % 2 || b.rows() == 0) ? a : b;
        if (from.rows() == 0) continue;
        const auto row = from.row(static_cast<Eigen::Index>(rng() % from.rows()));
        for (int k = 0; k < kDescriptorDim; ++k)
          e.features.descriptors(r, k) =
              static_cast<uint8_t>(std::clamp<long>(std::lround(row[k] + noise(rng)), 0, 255));
      }
      e.features.keypoints.resize(count);
      e.features.points.assign(count, Eigen::Vector3f::Zero());
      e.features.locations.assign(count, SurfacePoint{0, Eigen::Vector3f(1, 0, 0)});
      entries.push_back(std::move(e));
    }
    std::vector<const ObjectEntry*> pointers;
    for (const ObjectEntry& e : entries) pointers.push_back(&e);
    dst.PutObjects(pointers);
    for (size_t i = 0; i < entries.size(); ++i) progress.Step();
  }
  progress.Done();
  std::printf("synth-db %d objects in %s\n", n, dst_path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "";
  if (what == "distractors" && argc == 4) return Distractors(argv[2], std::stoi(argv[3]));
  if (what == "sift-floor") return SiftFloor(argc - 2, argv + 2);
  if (what == "resize" && argc == 6) {
    cv::Mat image = cv::imread(argv[2], cv::IMREAD_COLOR);
    if (image.empty()) return 1;
    cv::resize(image, image, cv::Size(std::stoi(argv[4]), std::stoi(argv[5])), 0, 0,
               cv::INTER_CUBIC);
    return cv::imwrite(argv[3], image) ? 0 : 1;
  }
  if (what == "synth-db" && argc == 5) return SynthDb(argv[2], argv[3], std::stoi(argv[4]));
  std::fprintf(stderr,
               "usage: scale_tools distractors OUT N | sift-floor PHOTOS... | synth-db SRC "
               "DST N | resize IN OUT W H\n");
  return 2;
}
