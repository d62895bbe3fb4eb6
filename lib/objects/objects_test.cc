#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <tuple>
#include <vector>

#include "objects/manifest.h"
#include "objects/sheet_template.h"
#include "objects/template_files.h"
#include "option_checks.h"
#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

// Parses `json` as OBJECTS/x/object.json and returns the error message ("" when valid).
std::string ManifestError(const std::string& json) {
  try {
    ParseManifest(json, "objs/x/object.json", false);
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

constexpr const char* kValid =
    R"({"name": "x", "kind": "developable", "material": "paper", "images": ["a.png"],
        "size_mm": [200, 100]})";

TEST(Manifest, ValidDevelopable) {
  const ObjectManifest m = ParseManifest(kValid, "objs/x/object.json", false);
  EXPECT_EQ(m.name, "x");
  EXPECT_EQ(m.kind, ObjectKind::kDevelopable);
  EXPECT_EQ(m.size_mm, Eigen::Vector2d(200, 100));
  EXPECT_EQ(m.deformation.kind, DeformationKind::kIsometric);
  EXPECT_EQ(m.ImagePath(0), fs::path("objs/x/a.png"));
}

TEST(Manifest, EveryDeformationModelWithItsParameters) {
  const auto parse = [](const std::string& fields) {
    return ParseManifest(R"({"name": "x", "kind": "developable", "material": "rubber",
                             "images": ["a.png"], "size_mm": [200, 100], )" +
                             fields + "}",
                         "objs/x/object.json", false)
        .deformation;
  };
  EXPECT_EQ(parse(R"("deformation": "extensible", "stiffness": 20)").stiffness, 20.0);
  EXPECT_EQ(parse(R"("deformation": "conformal")").kind, DeformationKind::kConformal);
  EXPECT_EQ(parse(R"("deformation": "rigid")").kind, DeformationKind::kRigid);
  EXPECT_EQ(parse(R"("deformation": "isometric")").kind, DeformationKind::kIsometric);
}

TEST(Manifest, ValidNonDevelopableWithCamera) {
  const ObjectManifest m = ParseManifest(
      R"({"name": "cushion", "kind": "non-developable", "material": "cloth",
          "images": ["1.jpg", "2.jpg", "3.jpg"], "extent_mm": 400,
          "camera": {"model": "PINHOLE", "width": 640, "height": 480,
                     "params": [500, 500, 320, 240]}})",
      "o/cushion/object.json", false);
  EXPECT_EQ(m.kind, ObjectKind::kNonDevelopable);
  EXPECT_EQ(m.extent_mm, 400);
  ASSERT_TRUE(m.camera.has_value());
  EXPECT_EQ(m.camera->params.size(), 4u);
}

struct BadCase {
  const char* json;
  const char* expected;  // substring of the message: file, field and what was expected
};

TEST(Manifest, BadInputNamesFileFieldAndExpectation) {
  const BadCase cases[] = {
      {R"({"kind": "developable", "material": "paper", "images": ["a.png"], "size_mm": [1, 1]})",
       "objs/x/object.json: name: missing required field"},
      {R"({"name": "Bad Name", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1]})",
       "name: expected [a-z0-9_-]+"},
      {R"({"name": "x", "kind": "rigid", "material": "p", "images": ["a"], "size_mm": [1, 1]})",
       "kind: expected \"developable\" or \"non-developable\", got \"rigid\""},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1]})",
       "size_mm: expected an array of 2 numbers"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": ["200", 100]})",
       "size_mm[0]: expected a number"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [0, 100]})",
       "size_mm: expected [W, H] with 0 < W, H <= 1e6 millimetres"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1e300, 100]})",
       "size_mm[0]: is 1e+300, expected a finite number"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [2e6, 100]})",
       "size_mm: expected [W, H] with 0 < W, H <= 1e6 millimetres"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1e999, 100]})",
       "invalid JSON"},
      {R"({"name": "x", "kind": "non-developable", "material": "p", "images": ["a", "b", "c"],
           "extent_mm": 1e300})",
       "extent_mm: is 1e+300, expected a finite number"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"]})",
       "size_mm: missing required field"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "size_mn": [1, 1]})",
       "size_mn: unknown field"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": [],
           "size_mm": [1, 1]})",
       "images: expected a non-empty array"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a", "b"],
           "size_mm": [1, 1]})",
       "images: a developable object takes exactly one photo"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "corners_px": [[0, 0], [10, 0], [0, 10], [10, 10]]})",
       "corners_px: expected a convex quadrilateral"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "corners_px": [[0, 0], [0, 10], [10, 10], [10, 0]]})",
       "corners_px: expected a convex quadrilateral"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "corners_px": [[0, 0], [10, 0], [10, 10]]})",
       "corners_px: expected 4 points"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "deformation": "elastic"})",
       "deformation: expected one of isometric, extensible, conformal, relief, rigid, got "
       "\"elastic\""},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "deformation": "extensible"})",
       "stiffness: required for \"deformation\": \"extensible\" (pixels of reprojection error"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "deformation": "extensible", "stiffness": 0})",
       "stiffness: expected 0 < stiffness <= 1e6"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "stiffness": 3})",
       "stiffness: only for \"deformation\": \"extensible\" (this object is isometric)"},
      {R"({"name": "x", "kind": "developable", "material": "p", "images": ["a"],
           "size_mm": [1, 1], "deformation": 3})",
       "deformation: expected a string"},
      {R"({"name": "x", "kind": "non-developable", "material": "p", "images": ["a", "b"],
           "extent_mm": 5})",
       "images: a non-developable object needs three or more views"},
      {R"({"name": "x", "kind": "non-developable", "material": "p", "images": ["a", "b", "c"]})",
       "extent_mm: missing required field"},
      {R"({"name": "x", "kind": "non-developable", "material": "p", "images": ["a", "b", "c"],
           "extent_mm": 5, "camera": {"model": "FISHEYE", "width": 1, "height": 1,
           "params": []}})",
       "camera.model: expected a COLMAP model"},
      {R"({"name": "x", "kind": "non-developable", "material": "p", "images": ["a", "b", "c"],
           "extent_mm": 5, "camera": {"model": "PINHOLE", "width": 1, "height": 1,
           "params": [1, 2]}})",
       "camera.params: expected an array of 4 numbers"},
      // By analogy with fuzz_result's camera: 1e10 pixels was cast to int (undefined).
      {R"({"name": "x", "kind": "non-developable", "material": "p", "images": ["a", "b", "c"],
           "extent_mm": 5, "camera": {"model": "PINHOLE", "width": 1e10, "height": 1,
           "params": [1, 2, 3, 4]}})",
       "camera.width/height: expected positive pixel sizes up to 65535"},
      {R"([1, 2])", "expected a JSON object"},
      {R"({"name": )", "invalid JSON"},
  };
  for (const BadCase& c : cases) {
    const std::string message = ManifestError(c.json);
    EXPECT_NE(message.find(c.expected), std::string::npos)
        << "input: " << c.json << "\nmessage: " << message;
    EXPECT_NE(message.find("objs/x/object.json"), std::string::npos) << message;
  }
}

// By analogy with fuzz_result: a format_version of 1e10 was cast to int (undefined behaviour).
TEST(TemplateFiles, FormatVersionIsComparedAsANumber) {
  testing::TempDir dir;
  fs::create_directories(dir / "x");
  WriteFileAtomic(dir / "x" / "template.json", R"({"format_version": 1e10, "name": "x"})");
  testing::ExpectError([&] { ReadTemplateDescription(dir / "x"); },
                       "template.json: format_version: expected 1, got 1");
}

// fuzz_template: a deformation (or notes, or points) that was no string threw nlohmann's
// type_error; points may not leave the folder either, as the template's other files.
TEST(TemplateFiles, OptionalFieldsAreCheckedAndNamed) {
  testing::TempDir dir;
  TemplateDescription t;
  t.dir = dir / "x";
  t.name = "x";
  t.object_json = "/objs/x/object.json";
  t.record.material = "paper";
  t.record.manifest = "{}";
  t.width_mm = 100;
  t.height_mm = 50;
  fs::create_directories(t.dir);
  WriteTemplateDescription(t);
  ASSERT_EQ(ReadTemplateDescription(t.dir).name, "x");
  const Json written = ReadJsonFile(t.dir / "template.json");
  for (const auto& [key, value, what] : std::vector<std::tuple<std::string, Json, std::string>>{
           {"deformation", Json::object({{"a", 1}}), "deformation: expected a string"},
           {"notes", 5, "notes: expected a string"},
           {"points", "../p.ply", "points: \"../p.ply\" is not a relative path inside"}}) {
    Json j = written;
    j[key] = value;
    WriteJsonFile(t.dir / "template.json", j);
    testing::ExpectError([&] { ReadTemplateDescription(t.dir); }, "template.json: " + what);
  }
}

TEST(Manifest, MissingPhotoIsNamed) {
  testing::TempDir dir;
  fs::create_directories(dir / "x");
  WriteFileAtomic(dir / "x" / "object.json", kValid);
  try {
    ReadManifest(dir / "x");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("images[0]: no such file"), std::string::npos) << e.what();
  }
}

TEST(Manifest, ConvexityCheck) {
  using Q = std::array<Eigen::Vector2d, 4>;
  EXPECT_TRUE(IsConvexClockwiseQuad(Q{{{0, 0}, {10, 1}, {11, 9}, {-1, 10}}}));
  EXPECT_FALSE(IsConvexClockwiseQuad(Q{{{0, 0}, {10, 0}, {2, 2}, {0, 10}}}));    // reflex
  EXPECT_FALSE(IsConvexClockwiseQuad(Q{{{0, 0}, {0, 10}, {10, 10}, {10, 0}}}));  // mirrored
}

// A photo rendered from a known sheet under a known homography: the template coordinates of
// the rectified features must agree with the sheet's own features' true coordinates.
TEST(SheetTemplate, RectifiedFeaturesAreWithinHalfAMillimetreOfTheTruth) {
  const cv::Mat sheet = ReadImage(testing::SampleData("objects/graffiti/graf1.png"), false);
  const double px_per_mm = 2.0;  // graf1 as a 400 x 320 mm poster
  const Eigen::Vector2d size(sheet.cols / px_per_mm, sheet.rows / px_per_mm);
  // Sheet pixels -> photo pixels: a perspective view from the upper left.
  cv::Mat H = (cv::Mat_<double>(3, 3) << 0.80, -0.12, 150, 0.05, 0.72, 90, 2.0e-4, -1.0e-4, 1.0);
  cv::Mat photo;
  cv::warpPerspective(sheet, photo, H, cv::Size(1100, 800), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                      cv::Scalar(40, 60, 80));
  std::array<Eigen::Vector2d, 4> corners;
  const double w = sheet.cols, h = sheet.rows;
  const std::vector<cv::Point2d> sheet_corners = {
      {-0.5, -0.5}, {w - 0.5, -0.5}, {w - 0.5, h - 0.5}, {-0.5, h - 0.5}};
  std::vector<cv::Point2d> photo_corners;
  cv::perspectiveTransform(sheet_corners, photo_corners, H);
  for (int i = 0; i < 4; ++i) corners[i] = {photo_corners[i].x, photo_corners[i].y};

  ObjectManifest m;
  m.name = "graffiti";
  m.size_mm = size;
  m.corners_px = corners;
  SheetOptions options;
  options.px_per_mm = px_per_mm;
  const SheetTemplate t = BuildSheetTemplate(photo, m, options, "rendered");
  EXPECT_NEAR(t.px_per_mm, px_per_mm, 1e-9);

  // Truth: features of the sheet itself, whose template coordinates are known exactly.
  const Features truth = ExtractFeatures(sheet, options.sift);
  cv::Mat a(static_cast<int>(t.features.size()), kDescriptorDim, CV_32F);
  cv::Mat b(static_cast<int>(truth.size()), kDescriptorDim, CV_32F);
  for (int i = 0; i < a.rows; ++i)
    for (int k = 0; k < kDescriptorDim; ++k) a.at<float>(i, k) = t.features.descriptors(i, k);
  for (int i = 0; i < b.rows; ++i)
    for (int k = 0; k < kDescriptorDim; ++k) b.at<float>(i, k) = truth.descriptors(i, k);
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(a, b, knn, 2);
  std::vector<double> errors;
  for (const auto& m2 : knn) {
    if (m2.size() < 2 || m2[0].distance > 0.6f * m2[1].distance) continue;
    const Keypoint& p = t.features.keypoints[m2[0].queryIdx];
    const Keypoint& q = truth.keypoints[m2[0].trainIdx];
    const Eigen::Vector2d uv = RectifiedPixelToMm(p.x, p.y, t.px_per_mm);
    const Eigen::Vector2d uv_true = RectifiedPixelToMm(q.x, q.y, px_per_mm);
    errors.push_back((uv - uv_true).norm());
  }
  ASSERT_GT(errors.size(), 200u);
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  const double p95 = errors[errors.size() * 95 / 100];
  std::printf("rectification: %zu matches, median %.3f mm, 95th percentile %.3f mm\n",
              errors.size(), median, p95);
  EXPECT_LT(median, 0.15);
  EXPECT_LT(p95, 0.5);
}

TEST(SheetTemplate, PlainPhotoHasTooFewFeatures) {
  const cv::Mat plain(400, 500, CV_8UC3, cv::Scalar(128, 128, 128));
  ObjectManifest m;
  m.name = "plain";
  m.size_mm = {250, 200};
  try {
    BuildSheetTemplate(plain, m, SheetOptions(), "plain.png");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("plain.png: features: too few features"),
              std::string::npos)
        << e.what();
  }
}

TEST(SheetEntry, GridMeshAndFeatureLocations) {
  Features f;
  f.image_width = 400;
  f.image_height = 200;
  f.descriptors.resize(3, kDescriptorDim);
  f.descriptors.setZero();
  f.keypoints = {{0, 0, 2, 0}, {199.5f, 99.5f, 2, 0}, {399, 199, 2, 0}};
  for (int i = 0; i < 3; ++i) f.descriptors(i, 0) = uint8_t(i + 1);
  ObjectRecord r;
  r.name = "s";
  const ObjectEntry e = MakeSheetEntry(r, {200, 100}, f, 2.0, 0, 400, std::nullopt);
  EXPECT_GT(e.mesh.NumVertices(), 300u);
  EXPECT_LT(e.mesh.NumVertices(), 500u);
  ASSERT_EQ(e.features.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const auto& loc = e.features.locations[i];
    const auto& face = e.mesh.faces[loc.face];
    Eigen::Vector2f p = Eigen::Vector2f::Zero();
    for (int k = 0; k < 3; ++k) p += loc.barycentric[k] * e.mesh.uv[face[k]];
    EXPECT_NEAR(p.x(), e.features.keypoints[i].x, 1e-4);
    EXPECT_NEAR(p.y(), e.features.keypoints[i].y, 1e-4);
    EXPECT_GE(loc.barycentric.minCoeff(), -1e-6);
    EXPECT_EQ(e.features.descriptors(static_cast<Eigen::Index>(i), 0), uint8_t(i + 1));
  }
  EXPECT_NEAR(e.features.keypoints[1].x, 100.0, 1e-6);  // centre pixel -> centre of the sheet
}

TEST(ObjectFolders, PruneListsTheRecordsWithoutAFolderAndRefusesAnEmptyFolder) {
  testing::TempDir tmp;
  for (const char* name : {"a", "b"}) {
    fs::create_directories(tmp / "objects" / name);
    WriteFileAtomic(tmp / "objects" / name / "object.json", "{}");
  }
  fs::create_directories(tmp / "objects" / "no-manifest");
  WriteFileAtomic(tmp / "objects" / "c", "a file");
  const std::set<std::string> folders = ObjectFolderNames(tmp / "objects");
  EXPECT_EQ(folders, (std::set<std::string>{"a", "b"}));
  std::vector<ObjectRecord> records(3);
  records[0].name = "a";
  records[1].name = "c";
  records[2].name = "no-manifest";
  EXPECT_EQ(ObjectsWithoutFolder(records, folders, tmp / "objects"),
            (std::vector<std::string>{"c", "no-manifest"}));
  EXPECT_THROW(ObjectFolderNames(tmp / "objects" / "c"), Error);
  fs::create_directories(tmp / "empty");
  EXPECT_THROW(ObjectsWithoutFolder(records, ObjectFolderNames(tmp / "empty"), tmp / "empty"),
               Error);
  EXPECT_TRUE(ObjectsWithoutFolder({}, {}, tmp / "empty").empty());
}

TEST(SheetOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  ExpectRefused<SheetOptions>("px_per_mm", [](SheetOptions& o) { o.px_per_mm = -1; });
  ExpectRefused<SheetOptions>("max_rectified_size",
                              [](SheetOptions& o) { o.max_rectified_size = 0; });
  ExpectRefused<SheetOptions>("min_features", [](SheetOptions& o) { o.min_features = -1; });
  ExpectRefused<SheetOptions>("max_features", [](SheetOptions& o) { o.sift.max_features = -1; });
}

}  // namespace
}  // namespace defrecon
