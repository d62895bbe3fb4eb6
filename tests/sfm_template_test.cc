// Non-developable objects through the real tools: sfm-template (COLMAP) and mesh-and-flatten
// (CGAL) on views of the rendered cushion, and every failure a non-zero exit naming the object
// with the database unchanged. Views are detected at 512 px so COLMAP runs in seconds.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "features/feature_file.h"
#include "geometry/mesh_io.h"
#include "objectdb/object_database.h"
#include "objects/manifest.h"
#include "objects/template_files.h"
#include "testing.h"
#include "util/files.h"
#include "util/json_io.h"

namespace defrecon {
namespace {

using testing::CommandResult;
using testing::RunTool;

class SfmTemplateTool : public ::testing::Test {
 protected:
  // OBJECTS/cushion/ with `views` consecutive views of the rendered cushion (and its camera).
  fs::path Cushion(const std::vector<int>& views, const std::string& folder = "objects") {
    const fs::path from = testing::SampleData("eval/objects/cushion");
    const fs::path dir = tmp_ / folder / "cushion";
    fs::create_directories(dir);
    Json j = ReadJsonFile(from / "object.json");
    Json images = Json::array();
    for (int v : views) {
      const std::string name = j["images"][v].get<std::string>();
      fs::copy_file(from / name, dir / name);
      images.push_back(name);
    }
    j["images"] = images;
    WriteFileAtomic(dir / "object.json", j.dump(2));
    return dir;
  }

  std::string Work() const { return (tmp_ / "work").string(); }
  std::string Db() const { return (tmp_ / "objects.db").string(); }

  // A database holding the developable box, as a reference for "unchanged".
  void IngestBox() {
    ASSERT_EQ(RunTool("sfm-template",
                      "-q -w " + Work() + " " + testing::SampleData("objects/box").string())
                  .exit_code,
              0);
    ASSERT_EQ(RunTool("mesh-and-flatten", "-q --db " + Db() + " " + Work() + "/box").exit_code, 0);
  }

  testing::TempDir tmp_;
};

TEST_F(SfmTemplateTool, CushionViewsBecomeAMeshedFlattenedObject) {
  const fs::path object = Cushion({0, 1, 2, 3, 4, 5});
  const CommandResult s = RunTool("sfm-template", "--max-image-size 512 --max-features 3000 -w " +
                                                      Work() + " " + object.string());
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_NE(s.err.find("of 6 views registered"), std::string::npos) << s.err;
  const fs::path work = tmp_ / "work" / "cushion";
  for (const char* f : {"template.json", "points.ply", "features.feat", "colmap/database.db",
                        "colmap/colmap.log", "colmap/sparse_txt/points3D.txt"})
    EXPECT_TRUE(fs::exists(work / f)) << f;
  const TemplateDescription t = ReadTemplateDescription(work);
  EXPECT_EQ(t.kind, ObjectKind::kNonDevelopable);
  EXPECT_GE(t.extra.value("registered_views", 0), 5);
  EXPECT_EQ(ReadPly(work / t.points_file).vertices.size(),
            ReadFeatureFile(work / t.features_file).size());

  const CommandResult mf =
      RunTool("mesh-and-flatten", "--vertices 300 --db " + Db() + " " + work.string());
  ASSERT_EQ(mf.exit_code, 0) << mf.err;
  EXPECT_NE(mf.err.find("LSCM mean angle distortion"), std::string::npos) << mf.err;
  const ObjectDatabase db(Db(), ObjectDatabase::Mode::kReadOnly);
  EXPECT_TRUE(db.Check().empty());
  const ObjectEntry e = db.LoadEntry("cushion");
  EXPECT_EQ(e.record.kind, ObjectKind::kNonDevelopable);
  ASSERT_TRUE(e.record.extent_mm.has_value());
  EXPECT_NEAR(*e.record.extent_mm, 240.089, 1e-3);
  EXPECT_NEAR(static_cast<double>(e.mesh.NumVertices()), 300, 60);
  ASSERT_EQ(e.face_metric.size(), e.mesh.NumFaces());
  EXPECT_GT(e.features.size(), 100u);
  // Equal areas: G's determinant (area scale P -> T squared) averages about 1 over T.
  double weighted = 0, area = 0;
  for (size_t f = 0; f < e.mesh.NumFaces(); ++f) {
    const Eigen::Vector3f& g = e.face_metric[f];
    const Eigen::Vector3i& face = e.mesh.faces[f];
    const float a = 0.5f * (e.mesh.vertices[face[1]] - e.mesh.vertices[face[0]])
                               .cross(e.mesh.vertices[face[2]] - e.mesh.vertices[face[0]])
                               .norm();
    weighted += a * std::sqrt(g[0] * g[2] - g[1] * g[1]);
    area += a;
  }
  EXPECT_NEAR(weighted / area, 1.0, 0.15);
  // Unchanged inputs: skipped.
  const CommandResult again =
      RunTool("sfm-template",
              "--max-image-size 512 --max-features 3000 -w " + Work() + " " + object.string());
  EXPECT_EQ(again.exit_code, 0);
  EXPECT_NE(again.err.find("up to date"), std::string::npos) << again.err;
}

// Two fresh runs on the same views give the same template, byte for byte (points, their
// features, the COLMAP model), with the tool itself on two threads: COLMAP runs on one
// (--colmap-threads 1, the default), where its RANSAC draws are in a fixed order.
TEST_F(SfmTemplateTool, TwoFreshRunsGiveTheSameTemplate) {
  const fs::path object = Cushion({0, 1, 2, 3, 4, 5});
  std::vector<fs::path> works;
  for (const char* run : {"run1", "run2"}) {
    works.push_back(tmp_ / run);
    const CommandResult s =
        RunTool("sfm-template", "-q -j 2 --max-image-size 512 --max-features 3000 -w " +
                                    works.back().string() + " " + object.string());
    ASSERT_EQ(s.exit_code, 0) << s.err;
  }
  for (const char* f : {"points.ply", "features.feat", "colmap/sparse_txt/points3D.txt",
                        "colmap/sparse_txt/images.txt", "colmap/sparse_txt/cameras.txt"}) {
    const std::string a = ReadFile(works[0] / "cushion" / f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_TRUE(a == ReadFile(works[1] / "cushion" / f)) << f << " differs between two runs";
  }
}

TEST_F(SfmTemplateTool, MissingColmapIsAClearFailure) {
  const fs::path object = Cushion({0, 1, 2});
  const CommandResult r =
      RunTool("sfm-template", "--colmap /nonexistent/colmap -w " + Work() + " " + object.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cushion/object.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/nonexistent/colmap"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp_ / "work" / "cushion"));
}

TEST_F(SfmTemplateTool, TooFewRegisteredViewsIsAClearFailure) {
  // Three views of the cushion and one of nothing.
  const fs::path object = Cushion({0, 1, 2, 3});
  cv::imwrite((object / "view_03.jpg").string(), cv::Mat(768, 1024, CV_8UC3, cv::Scalar::all(110)));
  const CommandResult r = RunTool("sfm-template", "--min-registered 1 --max-image-size 512 -w " +
                                                      Work() + " " + object.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cushion/object.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("colmap"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp_ / "work" / "cushion"));
}

// A work folder whose file system fills up during COLMAP: whatever fails first (COLMAP's
// exit, an empty or truncated model, a feature file), the error says the file system is full,
// and nothing is left in it. Sizes under what the pillow's work needs (about 2 MiB): COLMAP fails
// or leaves no model; needs root for the tmpfs mount, skipped otherwise.
TEST_F(SfmTemplateTool, AFullWorkFileSystemIsNamedAsTheCause) {
  for (const char* size : {"1200k", "1500k"}) {
    const fs::path work = tmp_ / (std::string("full-") + size);
    fs::create_directories(work);
    if (testing::RunShell("mount -t tmpfs -o size=" + std::string(size) + " tmpfs " + work.string())
            .exit_code != 0)
      GTEST_SKIP() << "cannot mount a tmpfs here (not root?)";
    const CommandResult r =
        RunTool("sfm-template",
                "-w " + work.string() + " " + testing::SampleData("objects/pillow").string());
    std::vector<fs::path> left;
    for (const auto& e : fs::directory_iterator(work)) left.push_back(e.path());
    testing::RunShell("umount " + work.string());
    EXPECT_EQ(r.exit_code, 1) << size;
    EXPECT_NE(r.err.find("pillow/object.json: the file system of " + work.string() + " is full"),
              std::string::npos)
        << size << ": " << r.err;
    EXPECT_TRUE(left.empty()) << size << ": " << left.front();
  }
}

TEST_F(SfmTemplateTool, ScatteredPointsAreRefusedAndTheDatabaseIsUnchanged) {
  IngestBox();
  const std::string before = testing::FileBytes(Db());
  // A template folder whose "points" fill a cube: no surface.
  const fs::path dir = tmp_ / "work" / "cloud";
  fs::create_directories(dir);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-100, 100);
  TriMesh points;
  Features features;
  for (int i = 0; i < 2000; ++i) {
    points.vertices.emplace_back(u(rng), u(rng), u(rng));
    features.keypoints.push_back({0, 0, 1, 0});
  }
  features.descriptors = Descriptors::Zero(2000, kDescriptorDim);
  WritePly(dir / "points.ply", points);
  WriteFeatureFile(dir / "features.feat", features);
  TemplateDescription t;
  t.dir = dir;
  t.name = "cloud";
  t.kind = ObjectKind::kNonDevelopable;
  t.object_json = (tmp_ / "objects/cloud/object.json").string();
  t.record.name = "cloud";
  t.record.kind = ObjectKind::kNonDevelopable;
  t.record.manifest = "{}";
  t.record.extent_mm = 200;
  t.texture_file.clear();
  t.points_file = "points.ply";
  WriteTemplateDescription(t);
  const CommandResult r = RunTool("mesh-and-flatten", "--db " + Db() + " " + dir.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cloud"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("surface"), std::string::npos) << r.err;
  EXPECT_EQ(testing::FileBytes(Db()), before) << "the database changed";
}

}  // namespace
}  // namespace defrecon
