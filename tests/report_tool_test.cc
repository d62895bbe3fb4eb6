// The batch report (tools/report) of a real batch: the sample objects ingested and the sample
// photos reconstructed with the pipelines, plus a photo that fails, the report written at the
// end of reconstruct.mk, then opened in headless Chromium (tests/report_browser.js): no
// console or page errors, every link resolves, every photo, object and failure of
// summary.json shown, every 3D viewer drawn, each page open in under 2 s.
#include <gtest/gtest.h>

#include <cstdio>
#include <regex>

#include "reconstruction/batch_summary.h"
#include "testing.h"
#include "util/files.h"

namespace defrecon {
namespace {

using testing::CommandResult;

// The sample objects and photos, and "broken.jpg", which is no image.
void PrepareBatch(const fs::path& dir) {
  fs::create_directories(dir / "images");
  for (const char* photo : {"box_in_scene.png", "graf3.png"})
    fs::copy_file(testing::SampleData("real") / photo, dir / "images" / photo);
  WriteFileAtomic(dir / "images" / "broken.jpg", "not a JPEG\n");
  const std::string db = (dir / "objects.db").string();
  testing::SaveResult(dir, "ingest",
                      testing::RunShell(testing::PipelineCommand("ingest.mk") +
                                        " -j2 OBJECTS=" + testing::SampleData("objects").string() +
                                        " DB=" + db + " WORK=" + (dir / "work").string()));
  testing::SaveResult(dir, "batch",
                      testing::RunShell(testing::PipelineCommand("reconstruct.mk") +
                                        " -j2 IMAGES=" + (dir / "images").string() + " DB=" + db +
                                        " OUT=" + (dir / "out").string()));
}

TEST(ReportToolSharedSetup, Prepare) {
  const fs::path dir = testing::SharedSetup::Prepare("report", PrepareBatch);
  const CommandResult ingest = testing::LoadResult(dir, "ingest");
  EXPECT_EQ(ingest.exit_code, 0) << ingest.out << ingest.err;
  // broken.jpg fails the batch, after the summary and the report.
  const CommandResult batch = testing::LoadResult(dir, "batch");
  EXPECT_NE(batch.exit_code, 0) << batch.out << batch.err;
  EXPECT_NE(batch.err.find("broken.jpg"), std::string::npos) << batch.err;
}

class ReportTool : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    try {
      shared_ = testing::SharedSetup::Get("report", PrepareBatch);
      batch_ = testing::LoadResult(shared_, "batch");
    } catch (const std::exception& e) {
      setup_error_ = e.what();
    }
  }
  void SetUp() override { ASSERT_TRUE(setup_error_.empty()) << setup_error_; }

  static fs::path Out() { return shared_ / "out"; }
  static std::string Db() { return (shared_ / "objects.db").string(); }

  // tests/report_browser.js on a report, with playwright-core of the build (report_web).
  static CommandResult Browse(const fs::path& report, const fs::path& screenshot) {
    const fs::path node_modules = testing::BinDir() / ".." / "report-web" / "node_modules";
    return testing::RunShell("node " +
                             (testing::SourceDir() / "tests" / "report_browser.js").string() + " " +
                             node_modules.string() + " " + report.string() + " " +
                             (Out() / kSummaryFile).string() + " " + screenshot.string());
  }

  testing::TempDir tmp_;
  static inline fs::path shared_;
  static inline CommandResult batch_;
  static inline std::string setup_error_;
};

TEST_F(ReportTool, WrittenAtTheEndOfTheBatchWithTheFailures) {
  EXPECT_NE(batch_.out.find("report in " + (Out() / "report" / "index.html").string()),
            std::string::npos)
      << batch_.out;
  ASSERT_TRUE(fs::exists(Out() / "report" / "index.html"));
  EXPECT_GE(fs::last_write_time(Out() / "report" / "index.html"),
            fs::last_write_time(Out() / kSummaryFile));
  const BatchSummary summary = ReadBatchSummary(Out());
  ASSERT_EQ(summary.failed.size(), 1u);
  EXPECT_EQ(summary.failed[0].photo, "broken");
  ASSERT_EQ(summary.per_photo.size(), 2u);
  EXPECT_GT(summary.objects_accepted, 0);
  const std::string index = ReadFile(Out() / "report" / "index.html");
  EXPECT_NE(index.find("data-failed=\"broken\""), std::string::npos);
  // reconstruct.mk gives the database: the objects' page, every object of it.
  const std::string objects = ReadFile(Out() / "report" / "objects.html");
  for (const char* name : {"box", "graffiti", "pillow", "sudoku"})
    EXPECT_NE(objects.find("data-db-object=\"" + std::string(name) + "\""), std::string::npos)
        << name;
}

TEST_F(ReportTool, OpensInHeadlessChromiumWithEveryViewerDrawn) {
  ASSERT_TRUE(fs::exists("/usr/bin/chromium") || std::getenv("CHROMIUM"))
      << "no Chromium: make deps installs Debian's chromium";
  const fs::path screenshot = tmp_ / "viewer.png";
  const CommandResult r = Browse(Out() / "report", screenshot);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("0 failed check(s)"), std::string::npos) << r.out << r.err;
  EXPECT_NE(r.out.find("index.html: opened in"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("objects.html: opened in"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(screenshot)) << r.out;
  std::printf("%s", r.out.c_str());
}

// The browser check fails for real: a mesh that does not load, a failure left out of the
// index and a broken link are each named.
TEST_F(ReportTool, BrowserCheckFailsOnABrokenReport) {
  const fs::path broken = tmp_ / "report";
  fs::copy(Out() / "report", broken, fs::copy_options::recursive);
  const BatchSummary summary = ReadBatchSummary(Out());
  ASSERT_FALSE(summary.per_photo.empty());
  ASSERT_FALSE(summary.per_photo[0].objects.empty());
  const std::string stem = summary.per_photo[0].photo, object = summary.per_photo[0].objects[0];
  fs::remove(broken / "photos" / stem / (object + ".mesh.js"));
  std::string index = ReadFile(broken / "index.html");
  index = std::regex_replace(index, std::regex("<tr data-failed=\"broken\">[\\s\\S]*?</tr>"), "");
  index = std::regex_replace(index, std::regex("thumbnail\\.jpg"), "thumbnail.png",
                             std::regex_constants::format_first_only);
  WriteFileAtomic(broken / "index.html", index);
  const CommandResult r = Browse(broken, tmp_ / "viewer.png");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("photos/" + stem + ".html: request failed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("viewers not drawn"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("failed photo broken missing"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("thumbnail.png: no such file"), std::string::npos) << r.out;
}

TEST_F(ReportTool, StaysWithinThreeTimesTheMeshesAndOverlaysItShows) {
  const fs::path dir = tmp_ / "r";
  const CommandResult r =
      testing::RunTool("report", Out().string() + " --db " + Db() + " -o " + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(r.err, m, std::regex(" ([0-9.]+) x the .* of the meshes and overlays")))
      << r.err;
  EXPECT_LE(std::stod(m[1]), 3.0) << r.err;
  EXPECT_GT(std::stod(m[1]), 0.0) << r.err;
  EXPECT_NE(r.err.find("2 photo(s), 1 failed"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir / "index.html"));
  // Quiet: nothing but errors.
  const CommandResult quiet =
      testing::RunTool("report", "-q " + Out().string() + " -o " + dir.string());
  EXPECT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_EQ(quiet.err, "");
  EXPECT_FALSE(fs::exists(dir / "objects.html"));  // replaced whole: this one without --db
}

TEST_F(ReportTool, RefusesToReplaceAFolderThatIsNotAReport) {
  const CommandResult r = testing::RunTool("report", Out().string() + " -o " + Out().string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("report: error: " + Out().string() +
                       ": exists and is not a report (no .defrecon-report in it)"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(fs::exists(Out() / kSummaryFile));
  const CommandResult no_batch = testing::RunTool("report", tmp_.path().string());
  EXPECT_EQ(no_batch.exit_code, 1);
  EXPECT_NE(no_batch.err.find("summary.json"), std::string::npos) << no_batch.err;
  const CommandResult usage = testing::RunTool("report", "--help");
  EXPECT_EQ(usage.exit_code, 0);
  EXPECT_NE(usage.out.find("--evaluation"), std::string::npos);
}

TEST_F(ReportTool, PipelineSkipsItWithReportZeroAndHasATargetForIt) {
  const std::string batch = testing::PipelineCommand("reconstruct.mk") +
                            " IMAGES=" + (shared_ / "images").string() + " DB=" + Db() +
                            " OUT=" + (tmp_ / "out").string() + " -n";
  const std::string report = testing::BinDir().string() + "/report -q --db";
  CommandResult r = testing::RunShell(batch);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(report), std::string::npos) << r.out;
  r = testing::RunShell(batch + " REPORT=0");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find(report), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--summarize"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(tmp_ / "out"));
  // The target 'report' (after a CLUSTER=slurm batch) writes it from what OUT holds.
  fs::copy(Out(), tmp_ / "out", fs::copy_options::recursive);
  fs::remove_all(tmp_ / "out" / "report");
  r = testing::RunShell(testing::PipelineCommand("reconstruct.mk") +
                        " IMAGES=" + (shared_ / "images").string() + " DB=" + Db() +
                        " OUT=" + (tmp_ / "out").string() + " report");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp_ / "out" / "report" / "index.html"));
}

}  // namespace
}  // namespace defrecon
