#include "imageio/image_io.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <opencv2/imgcodecs.hpp>

#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

// OpenCV's own reader is the reference: tools read what they read before, pixel for pixel.
TEST(ImageIo, ReadsWhatOpenCvReads) {
  const std::vector<fs::path> images = {testing::SampleData("eval/images/p00-poster.jpg"),
                                        testing::SampleData("eval/images/p06-three-objects.jpg")};
  std::vector<fs::path> all = images;
  for (const char* folder : {"objects", "real", "textures"})
    for (const auto& e : fs::recursive_directory_iterator(testing::SampleData(folder)))
      if (e.path().extension() == ".png" || e.path().extension() == ".jpg") all.push_back(e.path());
  ASSERT_GT(all.size(), 3u);
  for (const fs::path& p : all)
    for (bool grey : {true, false}) {
      const cv::Mat ours = ReadImage(p, grey);
      const cv::Mat theirs = cv::imread(p.string(), grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
      ASSERT_EQ(ours.type(), theirs.type()) << p;
      ASSERT_EQ(ours.size(), theirs.size()) << p;
      EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0) << p << (grey ? " grey" : " colour");
    }
}

TEST(ImageIo, PngRoundTripsExactlyAndJpegClosely) {
  testing::TempDir dir;
  cv::Mat colour(61, 83, CV_8UC3), grey(40, 30, CV_8UC1);
  cv::randu(colour, 0, 256);
  cv::randu(grey, 0, 256);
  WriteImage(dir / "c.png", colour);
  WriteImage(dir / "g.png", grey);
  EXPECT_EQ(cv::norm(ReadImage(dir / "c.png", false), colour, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(ReadImage(dir / "g.png", true), grey, cv::NORM_INF), 0);
  // OpenCV reads our files as we do.
  EXPECT_EQ(cv::norm(cv::imread((dir / "c.png").string()), colour, cv::NORM_INF), 0);
  cv::Mat smooth(64, 64, CV_8UC3);
  for (int r = 0; r < 64; ++r)
    for (int c = 0; c < 64; ++c) smooth.at<cv::Vec3b>(r, c) = cv::Vec3b(2 * r, 2 * c, 100);
  WriteImage(dir / "s.jpg", smooth, 95);
  EXPECT_LT(cv::norm(ReadImage(dir / "s.jpg", false), smooth, cv::NORM_L1) / smooth.total(), 6.0);
  EXPECT_EQ(
      cv::norm(ReadImage(dir / "s.jpg", false), cv::imread((dir / "s.jpg").string()), cv::NORM_INF),
      0);
}

// A JPEG whose EXIF says "rotate 90 degrees clockwise to view" (orientation 6), as phones
// write them: read upright, as cv::imread does.
TEST(ImageIo, JpegExifOrientationIsApplied) {
  cv::Mat tall(40, 20, CV_8UC3, cv::Scalar(0, 0, 0));
  tall(cv::Rect(0, 0, 20, 10)).setTo(cv::Scalar(255, 255, 255));  // white top
  std::vector<unsigned char> jpeg = EncodeImage(tall, ImageFormat::kJpeg, 95);
  // APP1: "Exif\0\0", big-endian TIFF header, IFD0 with one entry: 0x0112 SHORT 1 = 6.
  const unsigned char app1[] = {0xff, 0xe1, 0x00, 0x22, 'E',  'x',  'i',  'f',  0,
                                0,    'M',  'M',  0x00, 0x2a, 0x00, 0x00, 0x00, 0x08,
                                0x00, 0x01, 0x01, 0x12, 0x00, 0x03, 0x00, 0x00, 0x00,
                                0x01, 0x00, 0x06, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  jpeg.insert(jpeg.begin() + 2, app1, app1 + sizeof(app1));
  const cv::Mat ours = DecodeImage(jpeg.data(), jpeg.size(), false, "exif.jpg");
  const cv::Mat theirs = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(ours.size(), cv::Size(40, 20));  // rotated
  ASSERT_EQ(theirs.size(), ours.size());
  EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0);
  EXPECT_GT(ours.at<cv::Vec3b>(10, 35)[0], 200);  // the white top is now on the right
}

TEST(ImageIo, TiffPhotosReadAsOpenCvReadsThem) {
  testing::TempDir dir;
  const cv::Mat photo = cv::imread(testing::SampleData("real/graf3.png").string());
  ASSERT_TRUE(cv::imwrite((dir / "graf3.tif").string(), photo));
  for (bool grey : {false, true}) {
    const cv::Mat ours = ReadImage(dir / "graf3.tif", grey);
    const cv::Mat theirs =
        cv::imread((dir / "graf3.tif").string(), grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
    ASSERT_EQ(ours.type(), theirs.type());
    ASSERT_EQ(ours.size(), theirs.size());
    EXPECT_LE(cv::norm(ours, theirs, cv::NORM_INF), grey ? 1 : 0);
  }
  WriteFileAtomic(dir / "cut.tif", testing::FileBytes(dir / "graf3.tif").substr(0, 300));
  EXPECT_THROW(ReadImage(dir / "cut.tif", false), Error);
}

TEST(ImageIo, BadFilesFailNamingTheFile) {
  testing::TempDir dir;
  const auto expect_error = [&](const std::string& name, const std::string& bytes,
                                const std::string& what) {
    WriteFileAtomic(dir / name, bytes);
    try {
      ReadImage(dir / name, true);
      FAIL() << name << " was read";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error("empty.jpg", "", "empty file");
  expect_error("text.png", "hello, world", "not a JPEG, PNG or TIFF");
  cv::Mat m(50, 50, CV_8UC3, cv::Scalar(10, 20, 30));
  const std::vector<unsigned char> png = EncodeImage(m, ImageFormat::kPng);
  expect_error("cut.png", std::string(png.begin(), png.begin() + 60), "corrupt PNG");
  const std::vector<unsigned char> jpeg = EncodeImage(m, ImageFormat::kJpeg);
  std::string broken(jpeg.begin(), jpeg.end());
  for (size_t i = 20; i < 200 && i < broken.size(); ++i) broken[i] = static_cast<char>(0xff);
  expect_error("broken.jpg", broken, "corrupt JPEG");
  // A cut JPEG decodes (libjpeg pads it with grey) but is refused: it is not the photo.
  cv::Mat textured(120, 160, CV_8UC3);
  cv::randu(textured, 0, 256);
  const std::vector<unsigned char> full = EncodeImage(textured, ImageFormat::kJpeg);
  expect_error("cut.jpg", std::string(full.begin(), full.begin() + full.size() / 2),
               "truncated JPEG");
  // fuzz_image: the same with its end-of-image marker (libjpeg warns of a marker, not of the
  // end of the file) was decoded, a 132-megapixel one for over 10 s.
  expect_error("cut_closed.jpg",
               std::string(full.begin(), full.begin() + full.size() / 2) + "\xff\xd9",
               "truncated JPEG");
  EXPECT_THROW(ReadImage(dir / "missing.jpg", true), Error);
  EXPECT_THROW(WriteImage(dir / "x.bmp", m), Error);
  EXPECT_FALSE(fs::exists(dir / "x.bmp"));
}

// fuzz_image: a few hundred bytes whose header declares 58000 x 58000 pixels made the decoder
// allocate 10 GB. Refused before decoding, naming the file and its size.
TEST(ImageIo, ImagesOverTwoHundredMegapixelsAreRefused) {
  testing::TempDir dir;
  const cv::Mat m(16, 16, CV_8UC3, cv::Scalar(10, 20, 30));
  const auto put_be = [](std::vector<unsigned char>& bytes, size_t at, uint32_t value, int n) {
    for (int i = 0; i < n; ++i)
      bytes[at + i] = static_cast<unsigned char>(value >> 8 * (n - 1 - i));
  };
  const auto expect_refused = [&](const std::string& name, const std::vector<unsigned char>& bytes,
                                  const std::string& what) {
    WriteFileAtomic(dir / name, std::string(bytes.begin(), bytes.end()));
    testing::ExpectError([&] { ReadImage(dir / name, false); }, name + ": size: " + what);
  };
  // JPEG: height and width of the baseline frame header (SOF0), 5 and 7 bytes after it.
  std::vector<unsigned char> jpeg = EncodeImage(m, ImageFormat::kJpeg);
  size_t sof = 2;
  while (sof + 9 < jpeg.size() && !(jpeg[sof] == 0xff && jpeg[sof + 1] == 0xc0)) ++sof;
  ASSERT_LT(sof + 9, jpeg.size());
  put_be(jpeg, sof + 5, 20000, 2);
  put_be(jpeg, sof + 7, 20000, 2);
  expect_refused("huge.jpg", jpeg, "JPEG of 20000x20000 pixels");
  // PNG: IHDR's width and height, and its CRC over the chunk type and data.
  std::vector<unsigned char> png = EncodeImage(m, ImageFormat::kPng);
  put_be(png, 16, 20000, 4);
  put_be(png, 20, 20000, 4);
  put_be(png, 29, static_cast<uint32_t>(crc32(0, png.data() + 12, 17)), 4);
  expect_refused("huge.png", png, "PNG of 20000x20000 pixels");
}

// fuzz_image: an EXIF block whose first directory lies at 0xfffffffe made the orientation
// reader's bounds check wrap around in 32 bits and read 4 GB past the block (SEGV). A
// malformed EXIF block means no orientation, as a missing one.
TEST(ImageIo, ExifOffsetsPastTheBlockMeanNoOrientation) {
  testing::TempDir dir;
  cv::Mat m(24, 16, CV_8UC3);
  cv::randu(m, 0, 256);
  const std::vector<unsigned char> jpeg = EncodeImage(m, ImageFormat::kJpeg);
  const unsigned char exif[] = {0xff, 0xe1, 0, 18,   'E',  'x',  'i',  'f',  0, 0,
                                'M',  'M',  0, 0x2a, 0xff, 0xff, 0xff, 0xfe, 0, 0};
  std::string bytes(jpeg.begin(), jpeg.begin() + 2);  // SOI, then the EXIF block
  bytes.append(reinterpret_cast<const char*>(exif), sizeof(exif));
  bytes.append(jpeg.begin() + 2, jpeg.end());
  WriteFileAtomic(dir / "exif.jpg", bytes);
  WriteFileAtomic(dir / "plain.jpg", std::string(jpeg.begin(), jpeg.end()));
  EXPECT_EQ(cv::norm(ReadImage(dir / "exif.jpg", false), ReadImage(dir / "plain.jpg", false),
                     cv::NORM_INF),
            0);
}

}  // namespace
}  // namespace defrecon
