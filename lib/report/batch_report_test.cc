#include "report/batch_report.h"

#include <gtest/gtest.h>

#include "imageio/image_io.h"
#include "reconstruction/batch_summary.h"
#include "results/result_file.h"
#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

ResultObject Object(const std::string& name, int inliers) {
  ResultObject o;
  o.name = name;
  o.kind = "developable";
  o.matches = inliers + 10;
  o.inliers = inliers;
  o.mesh = name + ".ply";
  o.reprojection_rms_px = 1.25;
  o.extra["deformation"] = "isometric";
  return o;
}

// A batch of three photos: "a" with a good poster and a doubtful magazine (confidence,
// verdict, per-vertex quality: the results of the confidence work), "b" with an object as
// today's results have it (no confidence, no quality) and a rejected hypothesis, and "c"
// without a result (failed); its summary.json; and stand-ins for the web assets.
struct Batch {
  testing::TempDir tmp;
  fs::path out = tmp / "out", assets = tmp / "assets";
  Batch() {
    ImageResult a;
    a.image = "photos/a.jpg";
    a.camera = DefaultCamera(320, 240);
    a.objects = {Object("poster", 400), Object("magazine", 25)};
    a.objects[0].extra["confidence"] = 0.93;
    a.objects[0].extra["verdict"] = "good";
    a.objects[1].extra["confidence"] = 0.21;
    a.objects[1].extra["verdict"] = "doubtful";
    a.timings_ms = {{"recognize", 120}, {"reconstruct", 30}};
    TriMesh with_quality = MakeGridMesh(40, 30, 10);
    with_quality.quality.assign(with_quality.NumVertices(), 0.5f);
    const auto overlay = [](const fs::path& dir) {
      WriteImage(dir / "overlay.png", cv::Mat(240, 320, CV_8UC3, cv::Scalar(20, 200, 20)));
    };
    WriteResultFolder(out / "a", a, {{"poster", with_quality}, {"magazine", with_quality}},
                      overlay);
    ImageResult b = a;
    b.image = "photos/b.jpg";
    b.objects = {Object("poster", 90)};
    b.rejected = {{"sudoku", "too few inliers (4 < 12)", {{"inliers", 4}}}};
    b.timings_ms = {{"recognize", 80}};
    WriteResultFolder(out / "b", b, {{"poster", MakeGridMesh(40, 30, 10)}}, overlay);
    fs::create_directories(out / "c");
    WriteBatchSummary(out, SummarizeBatch(out, {"a", "b", "c"}));
    fs::create_directories(assets);
    for (const char* file : kReportAssetFiles) WriteFileAtomic(assets / file, "/* stand-in */\n");
  }
  ReportInputs Inputs() const { return {out, "", "", assets}; }
};

TEST(BatchReport, ShowsEveryPhotoObjectAndFailureWithConfidenceWhenWritten) {
  const Batch batch;
  const fs::path dir = batch.out / "report";
  const ReportStats stats = WriteBatchReport(batch.Inputs(), dir);
  EXPECT_EQ(stats.photos, 2u);
  EXPECT_EQ(stats.failed, 1u);
  EXPECT_EQ(stats.objects, 3u);
  EXPECT_GT(stats.bytes, 0u);
  EXPECT_EQ(stats.shown_bytes, fs::file_size(batch.out / "a" / "poster.ply") +
                                   fs::file_size(batch.out / "a" / "magazine.ply") +
                                   fs::file_size(batch.out / "b" / "poster.ply") +
                                   fs::file_size(batch.out / "a" / "overlay.png") +
                                   fs::file_size(batch.out / "b" / "overlay.png"));
  for (const char* file :
       {"index.html", "photos/a.html", "photos/b.html", "photos/a/poster.mesh.js",
        "photos/a/thumbnail.jpg", "photos/a/overlay.jpg", "assets/three.min.js", "assets/viewer.js",
        ".defrecon-report"})
    EXPECT_TRUE(fs::is_regular_file(dir / file)) << file;
  EXPECT_FALSE(fs::exists(dir / "objects.html"));  // no --db

  const std::string index = ReadFile(dir / "index.html");
  EXPECT_NE(index.find("data-photo=\"a\""), std::string::npos);
  EXPECT_NE(index.find("data-photo=\"b\""), std::string::npos);
  EXPECT_NE(index.find("data-failed=\"c\""), std::string::npos);
  EXPECT_NE(index.find("result.json"), std::string::npos);
  for (const char* object : {"a/poster", "a/magazine", "b/poster"})
    EXPECT_NE(index.find("data-object=\"" + std::string(object) + "\""), std::string::npos)
        << object;
  EXPECT_NE(index.find("<tr data-object=\"a/magazine\" class=\"doubtful\">"), std::string::npos);
  EXPECT_NE(index.find("0.93"), std::string::npos);
  EXPECT_NE(index.find("badge doubtful"), std::string::npos);
  EXPECT_NE(index.find("href=\"../a/result.json\""), std::string::npos);  // the batch's files
  // Confidence is written for some objects: the plot is inliers against it.
  EXPECT_NE(index.find("Inliers against confidence"), std::string::npos);
  EXPECT_EQ(testing::CountOccurrences(index, "<svg"), 2u);  // time by stage, inliers

  const std::string a = ReadFile(dir / "photos" / "a.html");
  EXPECT_EQ(testing::CountOccurrences(a, "<canvas class=\"viewer\""), 2u);
  EXPECT_NE(a.find("<section class=\"object doubtful\" id=\"obj-magazine\""), std::string::npos);
  EXPECT_NE(a.find("coloured by per-vertex quality"), std::string::npos);
  EXPECT_NE(a.find("<script src=\"../assets/three.min.js\">"), std::string::npos);
  EXPECT_NE(a.find("<script src=\"a/magazine.mesh.js\">"), std::string::npos);
  EXPECT_NE(a.find("href=\"../../a/poster.ply\""), std::string::npos);
  const std::string b = ReadFile(dir / "photos" / "b.html");
  EXPECT_NE(b.find("plain shading"), std::string::npos);
  EXPECT_NE(b.find("data-rejected=\"sudoku\""), std::string::npos);
  EXPECT_NE(b.find("too few inliers (4 &lt; 12)"), std::string::npos);
  EXPECT_NE(ReadFile(dir / "photos" / "a" / "poster.mesh.js").find("quality: \""),
            std::string::npos);
}

TEST(BatchReport, WorksWithoutConfidenceAndAddsTheErrorsOfAnEvaluation) {
  const Batch batch;
  // Today's results: no confidence, no verdict.
  ImageResult a = ReadResultFolder(batch.out / "a");
  for (ResultObject& o : a.objects) o.extra.erase("confidence"), o.extra.erase("verdict");
  WriteResultFolder(batch.out / "a", a,
                    {{"poster", MakeGridMesh(40, 30, 10)}, {"magazine", MakeGridMesh(40, 30, 10)}});
  WriteFileAtomic(batch.tmp / "evaluation.json",
                  R"({"objects": [{"image": "a", "name": "poster", "rmse_mm": 2.0,
                      "rmse_percent": 0.41, "median_percent": 0.3,
                      "rmse_scale_aligned_percent": 0.4}]})");
  ReportInputs inputs = batch.Inputs();
  const fs::path dir = batch.tmp / "elsewhere";
  WriteBatchReport(inputs, dir);
  std::string index = ReadFile(dir / "index.html");
  EXPECT_NE(index.find("Inliers against reprojection RMS"), std::string::npos);
  EXPECT_EQ(index.find("badge"), std::string::npos);
  EXPECT_EQ(index.find("error (RMSE"), std::string::npos);
  EXPECT_NE(index.find("href=\"../out/a/result.json\""), std::string::npos);
  inputs.evaluation = batch.tmp / "evaluation.json";
  WriteBatchReport(inputs, dir);  // replaces the report
  index = ReadFile(dir / "index.html");
  EXPECT_NE(index.find("error (RMSE, % diagonal)"), std::string::npos);
  EXPECT_NE(index.find("0.41%"), std::string::npos);
  EXPECT_NE(index.find("Inliers against the error measured"), std::string::npos);
  EXPECT_NE(ReadFile(dir / "photos" / "a.html").find("2.00 mm, 0.41% of the diagonal"),
            std::string::npos);
  // Nothing of the temporary folders is left beside it.
  for (const auto& entry : fs::directory_iterator(batch.tmp.path()))
    EXPECT_EQ(entry.path().filename().string().find(".elsewhere"), std::string::npos)
        << entry.path();
}

TEST(BatchReport, RefusesFoldersThatAreNotReportsAndNamesMissingFiles) {
  const Batch batch;
  // A folder of the user's (here the batch itself, or a photo's result) is never replaced.
  testing::ExpectError([&] { WriteBatchReport(batch.Inputs(), batch.out); },
                       "is not a report (no .defrecon-report in it)");
  testing::ExpectError([&] { WriteBatchReport(batch.Inputs(), batch.out / "a"); },
                       "is a photo's result folder");
  EXPECT_TRUE(fs::exists(batch.out / "a" / "result.json"));
  ReportInputs inputs = batch.Inputs();
  inputs.evaluation = batch.tmp / "missing.json";
  testing::ExpectError([&] { WriteBatchReport(inputs, batch.out / "report"); }, "missing.json");
  inputs = batch.Inputs();
  inputs.database = batch.tmp / "objects.db";
  testing::ExpectError([&] { WriteBatchReport(inputs, batch.out / "report"); },
                       "objects.db: no such file");
  inputs = batch.Inputs();
  fs::remove(batch.assets / "OrbitControls.js");
  testing::ExpectError([&] { WriteBatchReport(inputs, batch.out / "report"); },
                       "OrbitControls.js: missing: expected the report's web assets");
  EXPECT_FALSE(fs::exists(batch.out / "report"));
  // A mesh gone since the summary: named, and no report.
  WriteFileAtomic(batch.assets / "OrbitControls.js", "");
  fs::remove(batch.out / "b" / "poster.ply");
  testing::ExpectError([&] { WriteBatchReport(batch.Inputs(), batch.out / "report"); },
                       "poster.ply");
  EXPECT_FALSE(fs::exists(batch.out / "report"));
  fs::remove(batch.out / kSummaryFile);
  testing::ExpectError([&] { WriteBatchReport(batch.Inputs(), batch.out / "report"); },
                       "summary.json");
}

}  // namespace
}  // namespace defrecon
