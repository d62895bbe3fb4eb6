// Recognition benchmark: a database of >= 1000 objects cut from real photos Debian ships
// (opencv-doc examples, python3-skimage data); one-object query photos made by warping an
// object onto another photo's clutter. Reports index build time, database size, quantize +
// score time per query (2000 descriptors, one core) for 10, 100 and 1000 objects, and
// recall@1 / recall@5.
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <tuple>

#include "features/sift_extractor.h"
#include "objectdb/object_database.h"
#include "objectdb/sqlite.h"
#include "recognition/recognition_index.h"
#include "source_photos.h"
#include "util/files.h"
#include "util/progress.h"
#include "util/statistics.h"

using namespace defrecon;

namespace {

constexpr int kTile = 128;  // object size in pixels
constexpr int kMinObjectFeatures = 40;
constexpr size_t kObjects = 1000;

struct Tile {
  int photo;
  cv::Rect rect;
  Features features;
};

ObjectEntry MakeEntry(const std::string& name, const Features& f) {
  ObjectEntry e;
  e.record.name = name;
  e.record.kind = ObjectKind::kDevelopable;
  e.record.width_mm = kTile;
  e.record.height_mm = kTile;
  e.record.manifest = "{}";
  e.mesh = MakeGridMesh(kTile, kTile, kTile / 4.0);
  e.features.keypoints = f.keypoints;
  e.features.descriptors = f.descriptors;
  for (const Keypoint& k : f.keypoints) e.features.points.emplace_back(k.x, k.y, 0.f);
  e.features.locations.assign(f.size(), SurfacePoint{0, Eigen::Vector3f(1, 0, 0)});
  return e;
}

// The tile warped by a random homography (rotation, scale, perspective) onto a mirrored
// 400 x 300 crop of another photo, covering 30-60% of it, with noise and JPEG compression.
cv::Mat QueryPhoto(const cv::Mat& tile, const cv::Mat& background, uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&](double a, double b) { return a + (b - a) * ((rng() >> 11) * 0x1.0p-53); };
  const cv::Size size(400, 300);
  cv::Mat canvas;
  cv::Mat bg = background;
  if (bg.cols < size.width || bg.rows < size.height) cv::resize(bg, bg, size);
  const int x0 = static_cast<int>(uniform(0, bg.cols - size.width));
  const int y0 = static_cast<int>(uniform(0, bg.rows - size.height));
  // Mirrored, so the clutter is not itself a database object (the tiles come from these
  // photos; SIFT descriptors of a mirror image do not match the original's).
  cv::flip(bg(cv::Rect(x0, y0, size.width, size.height)), canvas, 1);
  const double side = std::sqrt(uniform(0.3, 0.6) * size.area());
  const double angle = uniform(-0.5, 0.5);
  const cv::Point2f centre(static_cast<float>(uniform(0.4, 0.6) * size.width),
                           static_cast<float>(uniform(0.4, 0.6) * size.height));
  std::vector<cv::Point2f> from = {{0, 0}, {kTile, 0}, {kTile, kTile}, {0, kTile}}, to;
  for (int i = 0; i < 4; ++i) {
    const double cx = (i == 1 || i == 2 ? 0.5 : -0.5) * side * uniform(0.85, 1.15);
    const double cy = (i >= 2 ? 0.5 : -0.5) * side * uniform(0.85, 1.15);
    to.emplace_back(centre.x + static_cast<float>(std::cos(angle) * cx - std::sin(angle) * cy),
                    centre.y + static_cast<float>(std::sin(angle) * cx + std::cos(angle) * cy));
  }
  const cv::Mat h = cv::getPerspectiveTransform(from, to);
  cv::Mat warped, mask;
  cv::warpPerspective(tile, warped, h, size, cv::INTER_LINEAR);
  cv::warpPerspective(cv::Mat(tile.size(), CV_8UC1, cv::Scalar(255)), mask, h, size,
                      cv::INTER_NEAREST);
  warped.copyTo(canvas, mask);
  cv::Mat noise(size, CV_16SC1);
  cv::randn(noise, 0, 3);
  cv::Mat noisy;
  canvas.convertTo(noisy, CV_16SC1);
  noisy += noise;
  noisy.convertTo(canvas, CV_8UC1);
  std::vector<unsigned char> jpeg;
  cv::imencode(".jpg", canvas, jpeg, {cv::IMWRITE_JPEG_QUALITY, 80});
  return cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
}

struct Query {
  size_t object;  // index into the object order
  Features features;
};

// Recall@1 and @5 of the queries whose object is among the first n.
std::pair<double, double> Recall(const RecognitionIndex& index, const std::vector<Query>& queries,
                                 const std::vector<std::string>& names, size_t n, size_t* count) {
  RankOptions options;
  options.max_hypotheses = 5;
  options.min_relative_score = 0;
  size_t at1 = 0, at5 = 0;
  *count = 0;
  for (const Query& q : queries) {
    if (q.object >= n) continue;
    ++*count;
    const auto h = RecognizeDescriptors(index, q.features.descriptors, options);
    for (size_t r = 0; r < h.size(); ++r) {
      if (h[r].name != names[q.object]) continue;
      at1 += r == 0;
      ++at5;
    }
  }
  return {static_cast<double>(at1) / *count, static_cast<double>(at5) / *count};
}

// Quantize + score time per query in ms (median over the timing queries), on this thread.
// Scoring is the tf-idf score and the word matches (what recognize ranks by).
std::pair<double, double> QueryTime(const RecognitionIndex& index,
                                    const std::vector<Descriptors>& timing) {
  std::vector<double> quantize, score;
  const RankOptions options;
  for (int rep = 0; rep < 3; ++rep) {
    for (const Descriptors& d : timing) {
      Stopwatch q;
      const std::vector<int> leaves = index.tree.Quantize(d);
      const WordCounts words = CountWords(leaves);
      quantize.push_back(q.Ms());
      Stopwatch s;
      const std::vector<double> scores = index.index.Score(words);
      const std::vector<uint32_t> matches =
          index.matcher.Votes(d, leaves, options.word_match_ratio);
      score.push_back(s.Ms());
      if (scores.empty() || matches.size() != scores.size()) std::printf("?");
    }
  }
  return {Median(quantize), Median(score)};
}

}  // namespace

int main() {
  Stopwatch total;
  const std::vector<fs::path> photos = DebianPhotos(/*skip_eval_textures=*/false);
  std::vector<cv::Mat> images;
  for (const fs::path& p : photos) {
    cv::Mat m = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    if (m.empty() || m.cols < kTile || m.rows < kTile) continue;
    images.push_back(m);
  }
  std::printf("bench_recognition: %zu source photos\n", images.size());

  // Non-overlapping tiles, each one object; textureless ones are left out.
  std::vector<Tile> tiles;
  for (size_t p = 0; p < images.size(); ++p)
    for (int y = 0; y + kTile <= images[p].rows; y += kTile)
      for (int x = 0; x + kTile <= images[p].cols; x += kTile)
        tiles.push_back({static_cast<int>(p), cv::Rect(x, y, kTile, kTile), {}});
  SiftOptions sift;
  Stopwatch extract;
  tbb::parallel_for(size_t{0}, tiles.size(), [&](size_t i) {
    tiles[i].features = ExtractFeatures(images[tiles[i].photo](tiles[i].rect).clone(), sift);
  });
  tiles.erase(std::remove_if(tiles.begin(), tiles.end(),
                             [](const Tile& t) { return t.features.size() < kMinObjectFeatures; }),
              tiles.end());
  std::mt19937_64 rng(42);
  std::shuffle(tiles.begin(), tiles.end(), rng);
  if (tiles.size() > kObjects) tiles.resize(kObjects);
  size_t descriptors = 0;
  for (const Tile& t : tiles) descriptors += t.features.size();
  std::printf(
      "objects: %zu tiles of %dx%d px, %zu descriptors (%.0f per object), extracted in %.1f s\n",
      tiles.size(), kTile, kTile, descriptors, double(descriptors) / tiles.size(),
      extract.Ms() / 1000);
  std::vector<std::string> names;
  for (size_t i = 0; i < tiles.size(); ++i) names.push_back("tile" + std::to_string(i));

  // Queries: objects 0-9 three times, 10-99 once, then 80 of 100-999.
  std::vector<size_t> query_objects;
  for (size_t i = 0; i < std::min<size_t>(10, tiles.size()); ++i)
    for (int k = 0; k < 3; ++k) query_objects.push_back(i);
  for (size_t i = 10; i < std::min<size_t>(100, tiles.size()); ++i) query_objects.push_back(i);
  for (size_t i = 100; i < tiles.size(); i += std::max<size_t>(1, (tiles.size() - 100) / 80))
    query_objects.push_back(i);
  std::vector<Query> queries(query_objects.size());
  tbb::parallel_for(size_t{0}, queries.size(), [&](size_t q) {
    const Tile& t = tiles[query_objects[q]];
    const int bg = static_cast<int>((t.photo + 1 + q * 7) % images.size()) == t.photo
                       ? static_cast<int>((t.photo + 1) % images.size())
                       : static_cast<int>((t.photo + 1 + q * 7) % images.size());
    const cv::Mat photo = QueryPhoto(images[t.photo](t.rect), images[bg], 1000 + q);
    queries[q] = {query_objects[q], ExtractFeatures(photo, sift)};
  });
  size_t query_desc = 0;
  for (const Query& q : queries) query_desc += q.features.size();
  std::printf(
      "queries: %zu one-object photos 400x300 (object 30-60%% of the area), %.0f features each\n",
      queries.size(), double(query_desc) / queries.size());

  // Timing queries: 2000 descriptors each, from whole photos.
  SiftOptions sift2000 = sift;
  sift2000.max_features = 2000;
  std::vector<Descriptors> timing;
  for (const cv::Mat& m : images) {
    if (timing.size() >= 20) break;
    Features f = ExtractFeatures(m, sift2000);
    if (f.size() == 2000) timing.push_back(f.descriptors);
  }
  std::printf("timing queries: %zu photos x 2000 descriptors\n\n", timing.size());

  const fs::path dir =
      fs::temp_directory_path() / ("bench_recognition_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::printf("%8s %10s %8s %9s %9s %8s %11s %11s %9s %9s\n", "objects", "db_MB", "leaves",
              "train_s", "index_s", "queries", "quantize_ms", "score_ms", "recall@1", "recall@5");
  RecognitionIndex big;                      // the largest database's, reused below
  std::vector<Descriptors> big_descriptors;  // its objects', in its order
  std::vector<std::tuple<size_t, double, double>> own_times;
  for (size_t n : {size_t{10}, size_t{100}, tiles.size()}) {
    if (n > tiles.size()) continue;
    const fs::path path = dir / ("objects_" + std::to_string(n) + ".db");
    ObjectDatabase db(path, ObjectDatabase::Mode::kCreate);
    for (size_t i = 0; i < n; ++i) db.PutObject(MakeEntry(names[i], tiles[i].features));
    Stopwatch index_clock;
    const IndexReport r = UpdateRecognitionIndex(db, IndexOptions());
    const double index_s = index_clock.Ms() / 1000;
    RecognitionIndex index = LoadRecognitionIndex(db);
    db.connection_for_tests().Exec("PRAGMA wal_checkpoint(TRUNCATE)");
    const double mb = fs::file_size(path) / 1e6;
    size_t count = 0;
    const auto [r1, r5] = Recall(index, queries, names, n, &count);
    std::pair<double, double> t;
    {
      tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
      t = QueryTime(index, timing);
    }
    own_times.emplace_back(n, t.first, t.second);
    std::printf("%8zu %10.1f %8d %9.2f %9.2f %8zu %11.2f %11.2f %9.3f %9.3f\n", n, mb, r.num_leaves,
                r.train_ms / 1000, index_s, count, t.first, t.second, r1, r5);
    if (n == tiles.size()) {
      for (const IndexedObject& o : index.objects)
        big_descriptors.push_back(db.LoadFeatures(o.id).descriptors);
      big = std::move(index);
    }
  }

  // Where the misses go: to another tile of the same photo (same texture), or elsewhere.
  {
    RankOptions one;
    one.max_hypotheses = 1;
    one.min_relative_score = 0;
    size_t misses = 0, same_photo = 0;
    for (const Query& q : queries) {
      const auto h = RecognizeDescriptors(big, q.features.descriptors, one);
      if (h.empty() || h[0].name == names[q.object]) continue;
      ++misses;
      const size_t got = std::stoul(h[0].name.substr(4));
      same_photo += tiles[got].photo == tiles[q.object].photo;
    }
    std::printf("\n%zu objects: %zu rank-1 misses, %zu of them another tile of the same photo\n",
                tiles.size(), misses, same_photo);
    for (int first_level = 2; first_level <= big.tree.depth(); ++first_level) {
      const RecognitionIndex variant =
          BuildRecognitionIndex(big.tree, big.objects, big_descriptors, first_level);
      size_t count = 0;
      const auto [r1, r5] = Recall(variant, queries, names, tiles.size(), &count);
      std::printf("  scoring levels %d-%d only: recall@1 %.3f, recall@5 %.3f\n", first_level,
                  big.tree.depth(), r1, r5);
    }
  }

  // The same (1000-object) tree with 10, 100, 1000 objects in the inverted files: the
  // index-vocab --add workflow, where the tree stays and the database grows.
  std::printf("\nsame tree (trained on all %zu objects), objects in the inverted files:\n",
              tiles.size());
  std::printf("%8s %11s %11s %11s %9s %9s\n", "objects", "quantize_ms", "score_ms", "total_ms",
              "recall@1", "recall@5");
  // The indexes first, then their timings interleaved round by round, so that the machine's
  // drift during the run (this VM varies by tens of percent) affects every size alike.
  std::vector<size_t> sizes;
  std::vector<RecognitionIndex> subs;
  for (size_t n : {size_t{10}, size_t{100}, tiles.size()}) {
    if (n > big.objects.size()) continue;
    sizes.push_back(n);
    subs.push_back(BuildRecognitionIndex(
        big.tree, std::vector<IndexedObject>(big.objects.begin(), big.objects.begin() + n),
        std::vector<Descriptors>(big_descriptors.begin(), big_descriptors.begin() + n)));
  }
  std::vector<std::vector<double>> quantize_ms(subs.size()), score_ms(subs.size());
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    for (int round = 0; round < 5; ++round)
      for (size_t k = 0; k < subs.size(); ++k) {
        const auto [q, sc] = QueryTime(subs[k], timing);
        quantize_ms[k].push_back(q);
        score_ms[k].push_back(sc);
      }
  }
  std::vector<double> same_total;
  for (size_t k = 0; k < subs.size(); ++k) {
    size_t count = 0;
    const auto [r1, r5] = Recall(subs[k], queries, names, sizes[k], &count);
    const double q = Median(quantize_ms[k]), sc = Median(score_ms[k]);
    same_total.push_back(q + sc);
    std::printf("%8zu %11.2f %11.2f %11.2f %9.3f %9.3f\n", sizes[k], q, sc, q + sc, r1, r5);
  }
  const double own_small = std::get<1>(own_times.front()) + std::get<2>(own_times.front());
  const double own_large = std::get<1>(own_times.back()) + std::get<2>(own_times.back());
  std::printf("\nquantize+score, 2000 descriptors, one core: %.2f ms at %zu objects (own tree)\n",
              own_large, std::get<0>(own_times.back()));
  std::printf("growth 10 -> %zu objects: %.2fx with each database's own tree, %.2fx on one tree\n",
              tiles.size(), own_large / own_small,
              same_total.size() >= 2 ? same_total.back() / same_total.front() : 0.0);

  // Real photos: the sample objects (sample_data/objects) among the 1000 tiles.
  {
    const fs::path path = dir / "objects_with_samples.db";
    ObjectDatabase db(path, ObjectDatabase::Mode::kCreate);
    for (size_t i = 0; i < tiles.size(); ++i) db.PutObject(MakeEntry(names[i], tiles[i].features));
    const fs::path samples = fs::path(DEFRECON_SOURCE_DIR) / "sample_data";
    for (const auto& [name, photo] : std::vector<std::pair<std::string, std::string>>{
             {"box", "objects/box/box.png"},
             {"graffiti", "objects/graffiti/graf1.png"},
             {"sudoku", "objects/sudoku/sudoku.png"}})
      db.PutObject(MakeEntry(name, ExtractFeaturesFromFile(samples / photo, sift)));
    UpdateRecognitionIndex(db, IndexOptions());
    const RecognitionIndex index = LoadRecognitionIndex(db);
    RankOptions top;
    top.max_hypotheses = 5;
    top.min_relative_score = 0;
    std::printf("\nreal photos against the %zu tiles + 3 sample objects:\n", tiles.size());
    for (const auto& [photo, name] : std::vector<std::pair<std::string, std::string>>{
             {"real/graf3.png", "graffiti"}, {"real/box_in_scene.png", "box"}}) {
      const Features f = ExtractFeaturesFromFile(samples / photo, sift);
      const auto h = RecognizeDescriptors(index, f.descriptors, top);
      int rank = 0;
      for (const Hypothesis& x : h)
        if (x.name == name) rank = x.rank;
      std::printf("  %-22s %-9s rank %s (top: %s %.3f)\n", photo.c_str(), name.c_str(),
                  rank ? std::to_string(rank).c_str() : ">5", h.empty() ? "-" : h[0].name.c_str(),
                  h.empty() ? 0.0 : h[0].score);
    }
  }
  fs::remove_all(dir);
  std::printf("bench_recognition: %.1f s\n", total.Ms() / 1000);
  return 0;
}
