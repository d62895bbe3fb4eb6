#include "reconstruction/batch_summary.h"

#include <gtest/gtest.h>

#include "results/result_file.h"
#include "testing.h"
#include "util/error.h"

namespace defrecon {
namespace {

// Two photos with results (one object, then none) and one whose result is missing.
void WriteBatch(const fs::path& out) {
  ImageResult a;
  a.image = "a.jpg";
  a.camera = DefaultCamera(640, 480);
  ResultObject poster;
  poster.name = "poster";
  poster.kind = "developable";
  poster.matches = 40;
  poster.inliers = 30;
  poster.mesh = "poster.ply";
  a.objects.push_back(poster);
  a.rejected.push_back({"box", "too few inliers", Json::object()});
  a.timings_ms = {{"recognize", 10}, {"reconstruct_refine", 4}};
  WriteResultFolder(out / "a", a, {{"poster", MakeGridMesh(10, 10, 5)}});
  ImageResult b = a;
  b.objects.clear();
  b.rejected.clear();
  b.timings_ms = {{"recognize", 20}};
  WriteResultFolder(out / "b", b, {});
  fs::create_directories(out / "c");
}

TEST(BatchSummary, CountsTypedResultsAndListsThePhotosWithout) {
  testing::TempDir tmp;
  WriteBatch(tmp.path());
  const BatchSummary s = SummarizeBatch(tmp.path(), {});
  EXPECT_EQ(s.photos, 3u);
  EXPECT_EQ(s.photos_with_results, 2);
  EXPECT_EQ(s.photos_with_objects, 1);
  EXPECT_EQ(s.objects_accepted, 1);
  EXPECT_EQ(s.hypotheses_rejected, 1);
  EXPECT_EQ(s.objects, (std::map<std::string, int>{{"poster", 1}}));
  EXPECT_EQ(s.total_ms.at("recognize"), 30);
  EXPECT_EQ(s.mean_per_photo_ms.at("recognize"), 15);
  EXPECT_EQ(s.mean_per_photo_ms.at("reconstruct_refine"), 2);
  ASSERT_EQ(s.failed.size(), 1u);
  EXPECT_EQ(s.failed[0].photo, "c");
  EXPECT_NE(s.failed[0].error.find("result.json"), std::string::npos) << s.failed[0].error;
  ASSERT_EQ(s.per_photo.size(), 2u);
  EXPECT_EQ(s.per_photo[0].objects, std::vector<std::string>{"poster"});
  EXPECT_EQ(s.per_photo[0].rejected, 1u);
  EXPECT_TRUE(s.per_photo[1].objects.empty());
  // The stems given are the batch, whatever else the folder holds.
  EXPECT_EQ(SummarizeBatch(tmp.path(), {"b"}).photos, 1u);
}

TEST(BatchSummary, WrittenAndReadBackWithEveryFieldTheSchemaRequires) {
  testing::TempDir tmp;
  WriteBatch(tmp.path());
  const BatchSummary s = SummarizeBatch(tmp.path(), {});
  WriteBatchSummary(tmp.path(), s);
  const Json j = ReadJsonFile(tmp.path() / kSummaryFile);
  const Json schema = ReadJsonFile(testing::SourceDir() / "schemas" / "summary.schema.json");
  for (const Json& field : schema["required"])
    EXPECT_TRUE(j.contains(field.get<std::string>())) << field;
  const BatchSummary r = ReadBatchSummary(tmp.path());
  EXPECT_EQ(SummaryToJson(r), SummaryToJson(s));
  EXPECT_EQ(r.per_photo[0].timings_ms, s.per_photo[0].timings_ms);
  Json bad = j;
  bad["per_photo"][0]["rejected"] = -1;
  EXPECT_THROW(SummaryFromJson(bad, "summary.json"), Error);
  bad = j;
  bad["format_version"] = 2;
  EXPECT_THROW(SummaryFromJson(bad, "summary.json"), Error);
}

}  // namespace
}  // namespace defrecon
