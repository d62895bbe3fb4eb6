#include "geometry/camera.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

TEST(OpenCvCamera, RoundTrips) {
  testing::TempDir dir;
  Camera c = DefaultCamera(640, 480);
  c.distortion = {-0.1, 0.02, 0.001, -0.002, 0};
  WriteOpenCvCamera(dir / "camera.yml", c);
  const Camera back = ReadOpenCvCamera(dir / "camera.yml");
  EXPECT_EQ(back.width, 640);
  EXPECT_EQ(back.K, c.K);
  EXPECT_EQ(back.distortion, c.distortion);
}

// fuzz_camera: a matrix node OpenCV cannot read (no dt; data of another length) escaped as
// cv::Exception; a 3x3 matrix of two channels was read as one. Refused naming the field.
TEST(OpenCvCamera, MalformedMatricesAreRefusedNamingTheField) {
  testing::TempDir dir;
  const std::string head = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n";
  const std::string k = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n";
  const std::string k_data = "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n";
  const std::string d = "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n";
  for (const auto& [text, field] : std::vector<std::pair<std::string, std::string>>{
           {head + k + k_data, "camera_matrix"},
           {head + k + "   dt: d\n   data: [ 500., 0., 320. ]\n", "camera_matrix"},
           {head + k +
                "   dt: \"2d\"\n   data: [ 500., 0., 0., 0., 320., 0., 0., 0., 500., 0., 240., "
                "0., 0., 0., 0., 0., 1., 0. ]\n",
            "camera_matrix"},
           {head + k + "   dt: d\n" + k_data + d + "   data: [ 0., 0., 0., 0., 0. ]\n",
            "distortion_coefficients"}}) {
    WriteFileAtomic(dir / "camera.yml", text);
    try {
      ReadOpenCvCamera(dir / "camera.yml");
      FAIL() << "accepted:\n" << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("camera.yml: " + field), std::string::npos)
          << e.what() << "\n"
          << text;
    }
  }
}

// fuzz_camera: OpenCV allocated the rows x cols of a matrix node (here 24 GB) before it
// compared them with its data.
TEST(OpenCvCamera, HugeMatricesAreRefusedBeforeTheyAreAllocated) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "camera.yml",
                  "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
                  "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                  "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
                  "distortion_coefficients: !!opencv-matrix\n   rows: 100000\n   cols: 20000\n"
                  "   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n");
  testing::ExpectError([&] { ReadOpenCvCamera(dir / "camera.yml"); },
                       "camera.yml: distortion_coefficients: expected a matrix of at most 16 x 16");
}

// fuzz_camera: OpenCV's YAML parser threw std::length_error (not cv::Exception) on this file;
// the layout check now refuses it first (and a parser's std::exception is still caught).
TEST(OpenCvCamera, FilesOpenCvCannotParseAreRefused) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "camera.yml",
                  "%YAML:1.0\n---\nimage_width: 1280\nimage_height: 720\n"
                  "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   :tdd \n"
                  "   data: [ 1300., 0.,2640., 0., 13.00, 360., 0., 0., 1. ]\n");
  testing::ExpectError([&] { ReadOpenCvCamera(dir / "camera.yml"); },
                       "camera.yml: line 8: expected \"key: value\"");
}

// fuzz_camera: OpenCV's YAML parser looped forever on a line starting with '-' after the end
// of a first document ("...", or a top-level block it left through a line not at column 0)
// and on a NUL byte; its XML parser crashed on "<?xml YAonML=". Files not laid out as OpenCV
// writes them are refused naming the line before OpenCV parses them.
TEST(OpenCvCamera, FilesNotLaidOutAsOpenCvWritesThemAreRefusedNamingTheLine) {
  testing::TempDir dir;
  for (const auto& [text, what] : std::vector<std::pair<std::string, std::string>>{
           {"%YAML:1.0\n---\na: 1\n...\n-\n", "line 4: expected \"key: value\""},
           {"%YAML:1.0\n---\na: 1\n---\nb: 2\n", "line 4: expected \"key: value\""},
           {"%YAML:1.0\n--- %:.\n0\n-", "line 2: expected nothing after ---"},
           {"%YAML:1.0\n---\n  image_width: 640\n0\n", "line 3: expected a key at column 0"},
           {"%YAML:1.0\n---\na: [ 1, 2,\n  3\n", "a sequence [ is not closed"},
           {std::string("%YAML:1.\0\nr\n   -]\n2\n", 20),
            "line 1: expected text, got the control character 0"},
           {"<?xml YAonML=", "line 1: expected =\"value\""},
           {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<a>1</b>\n", "line 3: expected the end"},
           {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<a>1</a>\n",
            "line 4: expected </opencv_storage>"},
           {"{\"image_width\": 640}", "line 1: expected \"key: value\""}}) {
    WriteFileAtomic(dir / "camera.yml", text);
    testing::ExpectError([&] { ReadOpenCvCamera(dir / "camera.yml"); }, "camera.yml: " + what);
  }
  // What OpenCV writes, with comments, in both formats, and the calibration file of
  // sample_data.
  Camera c = DefaultCamera(640, 480);
  c.distortion = {0.1, -0.05, 0, 0, 0.01, 0.08, -0.04, 0.005};
  WriteOpenCvCamera(dir / "camera.yml", c);
  const std::string written = testing::FileBytes(dir / "camera.yml");
  const size_t keys = written.find("---\n") + 4;
  WriteFileAtomic(dir / "camera.yml",
                  written.substr(0, keys) + "# calibrated, 0.3% RMS\n" + written.substr(keys));
  EXPECT_EQ(ReadOpenCvCamera(dir / "camera.yml").distortion, c.distortion);
  WriteOpenCvCamera(dir / "camera.xml", c);
  EXPECT_EQ(ReadOpenCvCamera(dir / "camera.xml").distortion, c.distortion);
  EXPECT_EQ(ReadOpenCvCamera(testing::SampleData("eval/images/camera.yml")).width, 1280);
}

}  // namespace
}  // namespace defrecon
