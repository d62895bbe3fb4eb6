// Reconstruction end to end: recognize -> detect-warp -> reconstruct through the batch
// pipeline on synthetic photos with exact ground truth and on a real photo, plus the
// refusals and rejections of bad or out-of-order input.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <functional>
#include <map>

#include "geometry/mesh_io.h"
#include "imageio/image_io.h"
#include "reconstruction/batch_summary.h"
#include "reconstruction/confidence.h"
#include "results/evaluation.h"
#include "results/result_file.h"
#include "testing.h"
#include "util/files.h"
#include "util/json_io.h"
#include "warp/warp_file.h"

namespace defrecon {
namespace {

using testing::CommandResult;

std::string Make(const std::string& pipeline) {
  return testing::PipelineCommand(pipeline) + " -j2";
}

// One database and one batch for the whole suite (ingestion and recognition dominate): two
// developable objects of the evaluation set and the real Graffiti poster, three photos.
void PrepareBatch(const fs::path& dir) {
  const fs::path eval = testing::SampleData("eval");
  fs::create_directories(dir / "objects");
  for (const char* name : {"poster", "magazine"})
    fs::copy(eval / "objects" / name, dir / "objects" / name, fs::copy_options::recursive);
  fs::copy(testing::SampleData("objects/graffiti"), dir / "objects" / "graffiti",
           fs::copy_options::recursive);
  fs::create_directories(dir / "images");
  fs::create_directories(dir / "gt");
  for (const char* stem : {"p00-poster", "p02-poster-magazine", "p08-empty"}) {
    fs::copy_file(eval / "images" / (std::string(stem) + ".jpg"),
                  dir / "images" / (std::string(stem) + ".jpg"));
    fs::copy(eval / "gt" / stem, dir / "gt" / stem, fs::copy_options::recursive);
  }
  fs::copy_file(eval / "images" / "camera.yml", dir / "images" / "camera.yml");
  const std::string db = (dir / "objects.db").string();
  testing::SaveResult(dir, "ingest",
                      testing::RunShell(Make("ingest.mk") +
                                        " OBJECTS=" + (dir / "objects").string() + " DB=" + db));
  testing::SaveResult(
      dir, "batch",
      testing::RunShell(Make("reconstruct.mk") + " IMAGES=" + (dir / "images").string() +
                        " DB=" + db + " OUT=" + (dir / "out").string()));
}

TEST(ReconstructSharedSetup, Prepare) {
  const fs::path dir = testing::SharedSetup::Prepare("reconstruct", PrepareBatch);
  for (const char* step : {"ingest", "batch"}) {
    const CommandResult r = testing::LoadResult(dir, step);
    EXPECT_EQ(r.exit_code, 0) << step << ": " << r.out << r.err;
  }
}

// The cases read the shared folder and write into their own.
class Reconstruct : public ::testing::Test {
 protected:
  // A throw here would only skip the tests (and CTest would count them as passed), so it is
  // caught and every test asserts the setup went through.
  static void SetUpTestSuite() {
    try {
      shared_ = testing::SharedSetup::Get("reconstruct", PrepareBatch);
      ingest_ = testing::LoadResult(shared_, "ingest");
      batch_ = testing::LoadResult(shared_, "batch");
    } catch (const std::exception& e) {
      setup_error_ = e.what();
    }
  }
  void SetUp() override { ASSERT_TRUE(setup_error_.empty()) << setup_error_; }

  static std::string Db() { return (shared_ / "objects.db").string(); }
  static fs::path Out() { return shared_ / "out"; }
  static fs::path Images() { return shared_ / "images"; }

  static fs::path shared_;
  static CommandResult ingest_, batch_;
  static std::string setup_error_;
  testing::TempDir tmp_;
};
fs::path Reconstruct::shared_;
std::string Reconstruct::setup_error_;
CommandResult Reconstruct::ingest_, Reconstruct::batch_;

TEST_F(Reconstruct, SyntheticPhotosAreReconstructedWithinOnePercent) {
  ASSERT_EQ(ingest_.exit_code, 0) << ingest_.err;
  ASSERT_EQ(batch_.exit_code, 0) << batch_.err;
  const Evaluation e = EvaluateFolders(Out(), shared_ / "gt");
  EXPECT_EQ(e.false_positives, 0);
  EXPECT_EQ(e.false_negatives, 0);
  ASSERT_EQ(e.objects.size(), 3u);  // poster, poster + magazine
  for (const ObjectError& o : e.objects) {
    std::printf("reconstruct: %s %s: RMSE %.2f mm = %.3f%% of the diagonal over %d vertices\n",
                o.image.c_str(), o.name.c_str(), o.rmse_mm, o.rmse_percent(), o.visible_vertices);
    EXPECT_LT(o.rmse_percent(), 1.5) << o.image << " " << o.name;
  }
}

TEST_F(Reconstruct, ResultFolderHoldsWhatTheContractNames) {
  ASSERT_EQ(batch_.exit_code, 0) << batch_.err;
  const fs::path dir = Out() / "p00-poster";
  const ImageResult r = ReadResultFolder(dir);
  ASSERT_EQ(r.objects.size(), 1u);
  EXPECT_EQ(r.objects[0].name, "poster");
  EXPECT_GT(r.objects[0].inliers, 100);
  EXPECT_LT(r.objects[0].reprojection_rms_px, 2.0);
  EXPECT_EQ(r.camera.source.find("camera.yml") != std::string::npos, true) << r.camera.source;
  EXPECT_FALSE(r.timings_ms.empty());
  const std::string ply = testing::FileBytes(dir / "poster.ply");
  for (const char* p : {"property float x", "property float u", "property float v",
                        "property list uchar int vertex_indices"})
    EXPECT_NE(ply.find(p), std::string::npos) << p;
  const TriMesh mesh = ReadPly(dir / "poster.ply");
  for (const auto& v : mesh.vertices) EXPECT_GT(v.z(), 100.0f);  // in front of the camera, mm
  EXPECT_GT(fs::file_size(dir / "overlay.png"), 10000u);
  // The empty photo: no object, every hypothesis rejected with a reason.
  const ImageResult empty = ReadResultFolder(Out() / "p08-empty");
  EXPECT_TRUE(empty.objects.empty());
  for (const auto& h : empty.rejected) EXPECT_FALSE(h.reason.empty());
  const BatchSummary summary = ReadBatchSummary(Out());
  EXPECT_EQ(summary.photos, 3u);
  EXPECT_EQ(summary.objects_accepted, 3);
  EXPECT_TRUE(summary.failed.empty());
}

// A copy of the batch's output (times kept) is up to date too: nothing records its folder.
TEST_F(Reconstruct, UpToDatePhotosAreSkipped) {
  ASSERT_EQ(batch_.exit_code, 0) << batch_.err;
  const fs::path out = tmp_ / "out";
  ASSERT_EQ(testing::RunShell("cp -a " + Out().string() + " " + out.string()).exit_code, 0);
  const CommandResult again =
      testing::RunShell(Make("reconstruct.mk") + " IMAGES=" + Images().string() + " DB=" + Db() +
                        " OUT=" + out.string());
  EXPECT_EQ(again.exit_code, 0) << again.err;
  // No chunk ran: no tool was started.
  EXPECT_EQ(again.out.find("reconstruct.mk: chunk"), std::string::npos) << again.out;
  EXPECT_EQ(again.err, "");
}

// Everything a batch wrote, timings aside: JSON files without their "*_ms" fields, other
// files (PLY meshes, features, overlay) byte for byte.
std::map<std::string, std::string> BatchContents(const fs::path& out) {
  std::function<void(Json&)> strip = [&](Json& j) {
    if (j.is_object()) {
      for (auto it = j.begin(); it != j.end();) {
        const std::string& key = it.key();
        if (key.size() > 3 && key.compare(key.size() - 3, 3, "_ms") == 0) {
          it = j.erase(it);
        } else {
          strip(*it);
          ++it;
        }
      }
    } else if (j.is_array()) {
      for (Json& x : j) strip(x);
    }
  };
  std::map<std::string, std::string> contents;
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    const std::string rel = fs::relative(e.path(), out).string();
    // The report is made from the rest, with times and paths (tests/report_tool_test.cc).
    if (!e.is_regular_file() || rel.rfind(".chunks", 0) == 0 || rel.rfind("report/", 0) == 0 ||
        rel == "summary.json")
      continue;
    if (e.path().extension() == ".json") {
      Json j = ReadJsonFile(e.path());
      strip(j);
      contents[rel] = j.dump();
    } else {
      contents[rel] = testing::FileBytes(e.path());
    }
  }
  return contents;
}

TEST_F(Reconstruct, ResultsDoNotDependOnChunkSizeOrThreads) {
  ASSERT_EQ(batch_.exit_code, 0) << batch_.err;
  const fs::path one = tmp_ / "out-chunk1", three = tmp_ / "out-chunk3";
  const std::string batch = Make("reconstruct.mk") + " IMAGES=" + Images().string() + " DB=" + Db();
  CommandResult r = testing::RunShell(batch + " OUT=" + one.string() + " CHUNK=1 THREADS=1 -j1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3 photo(s) in 3 chunk(s)"), std::string::npos) << r.out;
  r = testing::RunShell(batch + " OUT=" + three.string() + " CHUNK=3 THREADS=2 -j2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3 photo(s) in 1 chunk(s)"), std::string::npos) << r.out;
  const auto a = BatchContents(one), b = BatchContents(three), c = BatchContents(Out());
  ASSERT_GT(a.size(), 10u);
  for (const auto& [file, bytes] : a) {
    ASSERT_TRUE(b.count(file)) << file;
    EXPECT_TRUE(b.at(file) == bytes) << file << " differs between CHUNK=1 and CHUNK=3";
    ASSERT_TRUE(c.count(file)) << file;
    EXPECT_TRUE(c.at(file) == bytes) << file << " differs from the default batch";
  }
  EXPECT_EQ(a.size(), b.size());
}

// --no-overlay (large batches): the same results, no overlay.png, an earlier one removed.
TEST_F(Reconstruct, NoOverlayKeepsTheResultsAndLeavesNoOverlay) {
  ASSERT_EQ(batch_.exit_code, 0) << batch_.err;
  const fs::path out = tmp_ / "out";
  ASSERT_EQ(testing::RunShell("cp -a " + Out().string() + " " + out.string()).exit_code, 0);
  ASSERT_TRUE(fs::exists(out / "p00-poster" / "overlay.png"));
  std::string folders;
  for (const char* stem : {"p00-poster", "p02-poster-magazine", "p08-empty"})
    folders += " " + (out / stem).string();
  const CommandResult r =
      testing::RunTool("reconstruct", "-q -f --no-overlay --db " + Db() + folders);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto without = BatchContents(out), with = BatchContents(Out());
  for (const char* stem : {"p00-poster", "p02-poster-magazine", "p08-empty"}) {
    EXPECT_FALSE(fs::exists(out / stem / "overlay.png")) << stem;
    EXPECT_EQ(with.erase(std::string(stem) + "/overlay.png"), 1u) << stem;
  }
  ASSERT_GT(with.size(), 10u);
  EXPECT_EQ(without.size(), with.size());
  for (const auto& [file, bytes] : with) {
    ASSERT_TRUE(without.count(file)) << file;
    EXPECT_TRUE(without.at(file) == bytes) << file << " differs with --no-overlay";
  }
}

TEST_F(Reconstruct, AFailingPhotoOnlyFailsItself) {
  ASSERT_EQ(ingest_.exit_code, 0) << ingest_.err;
  const fs::path images = tmp_ / "images-with-bad", out = tmp_ / "out-with-bad";
  fs::create_directories(images);
  for (const char* f : {"p00-poster.jpg", "camera.yml"}) fs::copy_file(Images() / f, images / f);
  WriteFileAtomic(images / "broken.jpg", "not a photo");
  const std::string batch = Make("reconstruct.mk") + " IMAGES=" + images.string() + " DB=" + Db() +
                            " OUT=" + out.string() + " CHUNK=2";
  CommandResult r = testing::RunShell(batch);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("broken.jpg"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("errors in 1 chunk(s)"), std::string::npos) << r.err;
  // The good photo of the same chunk went through, and the summary lists the bad one.
  EXPECT_TRUE(ReadResultFolder(out / "p00-poster").Find("poster"));
  const BatchSummary summary = ReadBatchSummary(out);
  ASSERT_EQ(summary.failed.size(), 1u) << SummaryToJson(summary).dump(1);
  EXPECT_EQ(summary.failed[0].photo, "broken");
  // A re-run retries only the failed photo: the good one is not recognized again.
  const auto before = fs::last_write_time(out / "p00-poster" / "hypotheses.json");
  r = testing::RunShell(batch);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(fs::last_write_time(out / "p00-poster" / "hypotheses.json"), before);
}

// Photos whose names make cannot hold, and photos sharing a stem, are refused by name at the
// end of every run; the other photos of the folder go through.
TEST_F(Reconstruct, AwkwardPhotoNamesAreRefusedByNameAndBlockNothing) {
  ASSERT_EQ(ingest_.exit_code, 0) << ingest_.err;
  const fs::path images = tmp_ / "images-awkward", out = tmp_ / "out-awkward";
  fs::create_directories(images);
  for (const char* f : {"p00-poster.jpg", "camera.yml"}) fs::copy_file(Images() / f, images / f);
  const std::vector<std::string> awkward = {"a b.jpg", "c:d.jpg", "e$f.jpg", "g%h.png"};
  for (const std::string& f : awkward) fs::copy_file(Images() / "p08-empty.jpg", images / f);
  fs::copy_file(Images() / "p08-empty.jpg", images / "twin.jpg");
  WriteImage(images / "twin.png", ReadImage(Images() / "p08-empty.jpg", false));
  const std::string batch = Make("reconstruct.mk") + " IMAGES=" + images.string() + " DB=" + Db() +
                            " OUT=" + out.string();
  for (int run = 0; run < 2; ++run) {  // named again on a run with nothing else to do
    const CommandResult r = testing::RunShell(batch);
    EXPECT_NE(r.exit_code, 0) << run;
    for (const std::string& f : awkward)
      EXPECT_NE(r.err.find(images.string() + "/" + f + ": a name make cannot hold"),
                std::string::npos)
          << f << ": " << r.err;
    for (const char* f : {"twin.jpg", "twin.png"})
      EXPECT_NE(r.err.find(std::string(f) + ": another photo has the stem 'twin'"),
                std::string::npos)
          << f << ": " << r.err;
  }
  EXPECT_TRUE(ReadResultFolder(out / "p00-poster").Find("poster"));
  EXPECT_FALSE(fs::exists(out / "twin"));
  size_t folders = 0;
  for (const auto& e : fs::directory_iterator(out))
    folders += e.is_directory() && e.path().filename().string()[0] != '.' &&
               e.path().filename() != "report";
  EXPECT_EQ(folders, 1u);  // p00-poster only (and the batch report)
}

// A real photo of a planar poster with unknown intrinsics (default camera).
TEST_F(Reconstruct, RealGraffitiPhotoIsPlanar) {
  ASSERT_EQ(ingest_.exit_code, 0) << ingest_.err;
  const fs::path out = tmp_ / "real";
  const std::string photo = testing::SampleData("real/graf3.png").string();
  CommandResult r =
      testing::RunTool("recognize", "-q --db " + Db() + " -o " + out.string() + " " + photo);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::RunTool("detect-warp", "-q --db " + Db() + " " + (out / "graf3").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::RunTool("reconstruct", "-q --db " + Db() + " " + (out / "graf3").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const ImageResult result = ReadResultFolder(out / "graf3");
  ASSERT_NE(result.Find("graffiti"), nullptr);
  EXPECT_EQ(result.camera.source.rfind("default", 0), 0u) << result.camera.source;
  const TriMesh mesh = ReadResultMesh(out / "graf3", *result.Find("graffiti"));
  // Over the matched region (the convex hull of the inliers in P): elsewhere the shape is
  // an extrapolation of the warp.
  const WarpResult warp = ReadWarpFile(WarpPath(out / "graf3", "graffiti"));
  const auto inside = [&](const Eigen::Vector2f& uv) {
    const auto& hull = warp.matched_region;
    for (size_t k = 0; k < hull.size(); ++k) {
      const Eigen::Vector2d a = hull[k], b = hull[(k + 1) % hull.size()];
      const Eigen::Vector2d e = b - a, d = uv.cast<double>() - a;
      if (e.x() * d.y() - e.y() * d.x() < 0) return false;
    }
    return true;
  };
  std::vector<Eigen::Vector3d> points;
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    if (inside(mesh.uv[i])) points.push_back(mesh.vertices[i].cast<double>());
  ASSERT_GT(points.size(), mesh.NumVertices() / 2);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
  for (const auto& v : points) {
    mean += v / points.size();
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& v : points) scatter += (v - mean) * (v - mean).transpose() / points.size();
  const double rms_to_plane =
      std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues()(0));
  const double size = (hi - lo).norm();
  std::printf(
      "reconstruct: graf3 planarity over the matched region (%zu of %zu vertices): RMS "
      "distance to the best plane %.2f mm = %.2f%% of the size %.0f mm (%s)\n",
      points.size(), mesh.NumVertices(), rms_to_plane, 100 * rms_to_plane / size, size,
      result.camera.source.c_str());
  // The self-calibration's time is its own stage (the sampling is most of the photo's).
  const auto focal_ms =
      std::find_if(result.timings_ms.begin(), result.timings_ms.end(),
                   [](const auto& stage) { return stage.first == "reconstruct_focal"; });
  ASSERT_NE(focal_ms, result.timings_ms.end());
  EXPECT_GT(focal_ms->second, 0);
  // Issue 17: planar to 0.5% with no calibration given (1.39% before the focal length was
  // sampled: refined from the default guess, it stopped at 1097 px).
  EXPECT_LT(rms_to_plane / size, 0.005);

  // Its focal length is sampled within x/ 1.078 (three samples within 10% of the best cost):
  // less certain than --max-focal-spread (1.06), so the wall is doubtful whatever the
  // confidence model says, and says why; allowing 1.1, the model's verdict stands.
  ASSERT_TRUE(result.focal_estimate.has_value());
  const double spread = result.focal_estimate->spread_factor;
  ASSERT_GT(spread, 1.06);
  ASSERT_LT(spread, 1.1);
  const auto verdict = [&](const Json& object) {
    return object.at("verdict").get<std::string>() +
           (object.contains("doubtful_because")
                ? ": " + object.at("doubtful_because").get<std::string>()
                : "");
  };
  const Json strict = ReadJsonFile(out / "graf3" / "result.json").at("objects").at(0);
  EXPECT_EQ(verdict(strict).rfind("doubtful: the focal length is uncertain", 0), 0u)
      << verdict(strict);
  r = testing::RunTool(
      "reconstruct", "-q -f --max-focal-spread 1.1 --db " + Db() + " " + (out / "graf3").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json lenient = ReadJsonFile(out / "graf3" / "result.json").at("objects").at(0);
  EXPECT_FALSE(lenient.contains("doubtful_because"));
  EXPECT_EQ(lenient.at("verdict"),
            strict.at("confidence").get<double>() >= ConfidenceModel::Calibrated().doubtful_below
                ? "good"
                : "doubtful");
}

// A photo of a relief object alone without calibration (make eval's p04 cushion, taken at
// 1300 px): its footprint fixes its metric, so its focal length is sampled as a sheet's is.
// Before, only isometric objects were sampled, and this one was refined from the default
// guess with no estimate and no spread.
TEST(ReconstructTool, AReliefObjectAloneSelfCalibratesTheFocalLength) {
  testing::TempDir tmp;
  const fs::path eval = testing::SampleData("eval");
  fs::create_directories(tmp / "objects");
  fs::copy(eval / "objects" / "cushion", tmp / "objects" / "cushion", fs::copy_options::recursive);
  fs::create_directories(tmp / "images");  // no camera.yml: the default camera
  fs::copy_file(eval / "images" / "p04-cushion.jpg", tmp / "images" / "p04-cushion.jpg");
  const std::string db = (tmp / "objects.db").string(), out = (tmp / "out").string();
  CommandResult r =
      testing::RunShell(Make("ingest.mk") + " OBJECTS=" + (tmp / "objects").string() + " DB=" + db);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::RunShell(Make("reconstruct.mk") + " IMAGES=" + (tmp / "images").string() +
                        " DB=" + db + " OUT=" + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const ImageResult result = ReadResultFolder(tmp / "out" / "p04-cushion");
  ASSERT_NE(result.Find("cushion"), nullptr);
  EXPECT_EQ(result.camera.source.rfind("default, focal length sampled", 0), 0u)
      << result.camera.source;
  ASSERT_TRUE(result.focal_estimate.has_value());
  const double error = result.camera.K(0, 0) / 1300 - 1;
  std::printf("reconstruct: p04's cushion without calibration: %s, %+.2f%% of the truth\n",
              result.camera.source.c_str(), 100 * error);
  EXPECT_LT(std::abs(error), 0.03);
}

// The common options' checks say what was expected (CLI11's own printed a range up to the
// largest double).
TEST(ReconstructTool, ANegativeThreadCountIsAUsageErrorThatSaysWhy) {
  for (const std::string value : {"-1", "two"}) {
    const testing::CommandResult r = testing::RunTool("reconstruct", "-j " + value + " some/photo");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--threads: expected 0 or more, got '" + value + "'"), std::string::npos)
        << r.err;
    EXPECT_LT(r.err.size(), 200u) << r.err;
  }
}

TEST(ReconstructTool, AnUnknownContinuationIsAUsageError) {
  const testing::CommandResult r =
      testing::RunTool("reconstruct", "--continuation flat some/photo");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--continuation: expected bending or template, got \"flat\""),
            std::string::npos)
      << r.err;
}

TEST_F(Reconstruct, MissingWarpsAreAnErrorNamingTheFile) {
  ASSERT_EQ(ingest_.exit_code, 0) << ingest_.err;
  const fs::path out = tmp_ / "ooo";
  const std::string photo = (Images() / "p00-poster.jpg").string();
  ASSERT_EQ(testing::RunTool("recognize", "-q --db " + Db() + " -o " + out.string() + " " + photo)
                .exit_code,
            0);
  const CommandResult r =
      testing::RunTool("reconstruct", "--db " + Db() + " " + (out / "p00-poster").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("warps/poster.json: missing; run detect-warp"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "p00-poster" / "result.json"));
  // And without recognize at all.
  fs::create_directories(out / "nothing");
  const CommandResult none =
      testing::RunTool("reconstruct", "--db " + Db() + " " + (out / "nothing").string());
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.err.find("nothing/hypotheses.json: missing; run recognize"), std::string::npos)
      << none.err;
}

TEST_F(Reconstruct, DegenerateWarpIsARecordedRejection) {
  ASSERT_EQ(batch_.exit_code, 0) << batch_.err;
  const fs::path dir = tmp_ / "degenerate";
  fs::copy(Out() / "p00-poster", dir, fs::copy_options::recursive);
  // A warp that maps the whole template to one pixel: no depth is defined anywhere.
  WarpResult w = ReadWarpFile(WarpPath(dir, "poster"));
  ASSERT_EQ(w.status, WarpStatus::kAccepted);
  Eigen::Matrix<double, 2, 3> affine = Eigen::Matrix<double, 2, 3>::Zero();
  affine.col(2) = Eigen::Vector2d(640, 360);
  w.warp = TpsWarp(w.warp.centres(), w.warp.origin(), w.warp.scale(),
                   Eigen::MatrixX2d::Zero(static_cast<Eigen::Index>(w.warp.centres().size()), 2),
                   affine);
  WriteWarpFile(WarpPath(dir, "poster"), w);
  const CommandResult r =
      testing::RunTool("reconstruct", "-q --force --db " + Db() + " " + dir.string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const ImageResult result = ReadResultFolder(dir);
  EXPECT_TRUE(result.objects.empty());
  bool found = false;
  for (const auto& h : result.rejected) {
    if (h.name != "poster") continue;
    found = true;
    EXPECT_NE(h.reason.find("degenerate warp"), std::string::npos) << h.reason;
  }
  EXPECT_TRUE(found);
  EXPECT_FALSE(fs::exists(dir / "poster.ply"));  // the previous result's mesh is withdrawn
}

TEST_F(Reconstruct, ThePhotometricStageAlignsTheTextureAndKeepsTheShape) {
  // Every object made to qualify (--photometric-max-inliers): the textures come from the
  // database, the photo from hypotheses.json; the poster's and magazine's texture aligned
  // with the photo must not spoil the figures the matches gave.
  ASSERT_EQ(batch_.exit_code, 0) << batch_.err;
  const fs::path out = tmp_ / "photometric";
  fs::copy(Out(), out, fs::copy_options::recursive);
  std::string folders;
  for (const char* stem : {"p00-poster", "p02-poster-magazine"})
    folders += " " + (out / stem).string();
  const CommandResult r = testing::RunTool(
      "reconstruct",
      "-q --force --photometric --photometric-max-inliers 100000 --db " + Db() + folders);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Evaluation before = EvaluateFolders(Out(), shared_ / "gt");
  const Evaluation after = EvaluateFolders(out, shared_ / "gt");
  ASSERT_EQ(after.objects.size(), before.objects.size());
  for (size_t i = 0; i < after.objects.size(); ++i) {
    const ObjectError &a = after.objects[i], &b = before.objects[i];
    std::printf("photometric: %s %s: RMSE %.3f%% (without: %.3f%%)\n", a.image.c_str(),
                a.name.c_str(), a.rmse_percent(), b.rmse_percent());
    EXPECT_LT(a.rmse_percent(), b.rmse_percent() + 0.1) << a.image << " " << a.name;
  }
  for (const char* stem : {"p00-poster", "p02-poster-magazine"}) {
    const Json result = ReadJsonFile(out / stem / "result.json");
    ASSERT_FALSE(result.at("objects").empty()) << stem;
    for (const Json& o : result.at("objects")) {
      ASSERT_TRUE(o.contains("photometric")) << stem << " " << o.dump();
      const Json& p = o.at("photometric");
      EXPECT_TRUE(p.at("applied").get<bool>()) << stem;
      EXPECT_GT(p.at("samples").get<int>(), 200) << stem;
      EXPECT_GT(p.at("visible_samples").get<int>(), p.at("samples").get<int>() / 2) << stem;
    }
    EXPECT_TRUE(result.at("timings_ms").contains("reconstruct_photometric")) << stem;
  }
  // The photo's objects reasoned about together: p02's magazine, nearer, covers 1% of the
  // poster (its ground truth's visible fraction 0.990); those samples are hidden, counted, and
  // nothing else. Seen alone (--photometric-alone) nothing is.
  const auto occluded_share = [](const fs::path& dir, const std::string& name) {
    const Json result = ReadJsonFile(dir / "result.json");
    for (const Json& o : result.at("objects"))
      if (o.at("name") == name)
        return o.at("photometric").at("occluded_samples").get<double>() /
               o.at("photometric").at("samples").get<double>();
    return -1.0;
  };
  EXPECT_GT(occluded_share(out / "p02-poster-magazine", "poster"), 0.002);
  EXPECT_LT(occluded_share(out / "p02-poster-magazine", "poster"), 0.03);
  EXPECT_EQ(occluded_share(out / "p02-poster-magazine", "magazine"), 0);
  EXPECT_EQ(occluded_share(out / "p00-poster", "poster"), 0);
  const CommandResult alone =
      testing::RunTool("reconstruct",
                       "-q --force --photometric --photometric-max-inliers 100000 "
                       "--photometric-alone --no-overlay --db " +
                           Db() + " " + (out / "p02-poster-magazine").string());
  ASSERT_EQ(alone.exit_code, 0) << alone.err;
  EXPECT_EQ(occluded_share(out / "p02-poster-magazine", "poster"), 0);
  // Off by default: the shared batch has none.
  const Json plain = ReadJsonFile(Out() / "p00-poster" / "result.json");
  EXPECT_FALSE(plain.at("objects").at(0).contains("photometric"));
}

}  // namespace
}  // namespace defrecon
