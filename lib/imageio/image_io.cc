#include "imageio/image_io.h"

// clang-format off
#include <cstdio>  // jpeglib.h needs FILE
#include <jpeglib.h>
#include <jerror.h>
// clang-format on
#include <png.h>
#include <tiffio.h>

#include <csetjmp>
#include <cstring>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

// Up to 200 megapixels, the largest phone photos (16320 x 12240): a larger size in a header
// is rather a corrupt file, and decoding it would take gigabytes.
constexpr uint64_t kMaxImagePixels = 200'000'000;

bool TooLarge(uint64_t width, uint64_t height) { return width * height > kMaxImagePixels; }

[[noreturn]] void FailTooLarge(const std::string& where, const char* format, uint64_t width,
                               uint64_t height) {
  Fail(where, "size",
       std::string(format) + " of " + std::to_string(width) + "x" + std::to_string(height) +
           " pixels, expected at most 200 megapixels");
}

// libjpeg and libpng report errors by calling back; both jump back to the caller, which then
// fails with the library's message. Nothing with a destructor lives between the setjmp and
// the library calls that may jump.
struct JpegError {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {};
  bool truncated = false;  // libjpeg fills the rest of a cut file with grey and only warns
};

void OnJpegError(j_common_ptr info) {
  JpegError* e = reinterpret_cast<JpegError*>(info->err);
  (*info->err->format_message)(info, e->message);
  std::longjmp(e->jump, 1);
}

void IgnoreJpegMessage(j_common_ptr) {}

// Warnings (level -1) are not fatal, except the data ending before the image: at the end of
// the file, or at a marker (the end of the image's, cut short).
void OnJpegMessage(j_common_ptr info, int level) {
  if (level < 0 && (info->err->msg_code == JWRN_JPEG_EOF || info->err->msg_code == JWRN_HIT_MARKER))
    reinterpret_cast<JpegError*>(info->err)->truncated = true;
}

uint16_t Get16(const unsigned char* p, bool little) {
  return little ? static_cast<uint16_t>(p[0] | p[1] << 8) : static_cast<uint16_t>(p[0] << 8 | p[1]);
}
uint32_t Get32(const unsigned char* p, bool little) {
  return little ? static_cast<uint32_t>(Get16(p, true) | Get16(p + 2, true) << 16)
                : static_cast<uint32_t>(Get16(p, false) << 16 | Get16(p + 2, false));
}

// The EXIF orientation (1-8) of an APP1 marker's payload; 1 when absent or malformed. Not
// inlined into the decoder, whose setjmp would make its locals unreliable.
[[gnu::noinline]] int ExifOrientation(const unsigned char* data, size_t size) {
  if (size < 14 || std::memcmp(data, "Exif\0\0", 6) != 0) return 1;
  const unsigned char* tiff = data + 6;
  const size_t n = size - 6;
  const bool little = tiff[0] == 'I' && tiff[1] == 'I';
  if (!little && !(tiff[0] == 'M' && tiff[1] == 'M')) return 1;
  const uint32_t ifd = Get32(tiff + 4, little);
  if (size_t{ifd} + 2 > n) return 1;  // in size_t: ifd + 2 wraps around in 32 bits
  const uint16_t entries = Get16(tiff + ifd, little);
  for (uint32_t e = 0; e < entries; ++e) {
    const size_t at = ifd + 2 + 12 * static_cast<size_t>(e);
    if (at + 12 > n) return 1;
    if (Get16(tiff + at, little) == 0x0112) {
      const int value = Get16(tiff + at + 8, little);
      return value >= 1 && value <= 8 ? value : 1;
    }
  }
  return 1;
}

// What cv::imread does with the orientation tag.
cv::Mat Oriented(const cv::Mat& image, int orientation) {
  cv::Mat out;
  switch (orientation) {
    case 2:
      cv::flip(image, out, 1);
      return out;
    case 3:
      cv::flip(image, out, -1);
      return out;
    case 4:
      cv::flip(image, out, 0);
      return out;
    case 5:
      cv::transpose(image, out);
      return out;
    case 6:
      cv::transpose(image, out);
      cv::flip(out, out, 1);
      return out;
    case 7:
      cv::transpose(image, out);
      cv::flip(out, out, -1);
      return out;
    case 8:
      cv::transpose(image, out);
      cv::flip(out, out, 0);
      return out;
    default:
      return image;
  }
}

// Adobe's inverted CMYK to BGR, or to grey with the luma weights (as OpenCV).
cv::Mat FromCmyk(const cv::Mat& cmyk, bool grey) {
  cv::Mat out(cmyk.rows, cmyk.cols, grey ? CV_8UC1 : CV_8UC3);
  for (int r = 0; r < cmyk.rows; ++r)
    for (int c = 0; c < cmyk.cols; ++c) {
      const unsigned char* p = cmyk.ptr<unsigned char>(r) + 4 * c;
      const int k = p[3];
      const int red = k - ((255 - p[0]) * k >> 8), green = k - ((255 - p[1]) * k >> 8),
                blue = k - ((255 - p[2]) * k >> 8);
      if (grey) {
        out.at<unsigned char>(r, c) =
            cv::saturate_cast<unsigned char>(0.299 * red + 0.587 * green + 0.114 * blue);
      } else {
        out.at<cv::Vec3b>(r, c) =
            cv::Vec3b(static_cast<unsigned char>(blue), static_cast<unsigned char>(green),
                      static_cast<unsigned char>(red));
      }
    }
  return out;
}

cv::Mat DecodeJpeg(const unsigned char* data, size_t size, bool grey, const std::string& where) {
  jpeg_decompress_struct info;
  JpegError error;
  info.err = jpeg_std_error(&error.manager);
  error.manager.error_exit = OnJpegError;
  error.manager.emit_message = OnJpegMessage;
  cv::Mat image;
  int orientation = 1;
  bool cmyk = false;
  if (setjmp(error.jump)) {
    jpeg_destroy_decompress(&info);
    Fail(where, "", std::string("corrupt JPEG (") + error.message + ")");
  }
  jpeg_create_decompress(&info);
  jpeg_mem_src(&info, data, static_cast<unsigned long>(size));
  jpeg_save_markers(&info, JPEG_APP0 + 1, 0xffff);
  jpeg_read_header(&info, TRUE);
  if (TooLarge(info.image_width, info.image_height)) {
    const uint64_t width = info.image_width, height = info.image_height;
    jpeg_destroy_decompress(&info);
    FailTooLarge(where, "JPEG", width, height);
  }
  for (jpeg_saved_marker_ptr m = info.marker_list; m; m = m->next)
    if (m->marker == JPEG_APP0 + 1) orientation = ExifOrientation(m->data, m->data_length);
  cmyk = info.jpeg_color_space == JCS_CMYK || info.jpeg_color_space == JCS_YCCK;
  info.out_color_space = cmyk ? JCS_CMYK : grey ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_start_decompress(&info);
  image.create(static_cast<int>(info.output_height), static_cast<int>(info.output_width),
               CV_8UC(info.output_components));
  // Decoding stops where the data does: the padding of a cut file (up to 200 megapixels of
  // grey from a few hundred bytes) is not decoded and converted for nothing.
  while (info.output_scanline < info.output_height && !error.truncated) {
    JSAMPROW row = image.ptr<unsigned char>(static_cast<int>(info.output_scanline));
    jpeg_read_scanlines(&info, &row, 1);
  }
  if (!error.truncated) jpeg_finish_decompress(&info);
  jpeg_destroy_decompress(&info);
  if (error.truncated) Fail(where, "", "truncated JPEG (its data ends before the image does)");
  if (cmyk) image = FromCmyk(image, grey);
  return Oriented(image, orientation);
}

struct PngReader {
  const unsigned char* data;
  size_t size, at;
};

void ReadPngBytes(png_structp png, png_bytep out, png_size_t n) {
  PngReader* r = static_cast<PngReader*>(png_get_io_ptr(png));
  if (n > r->size - r->at) png_error(png, "truncated file");
  std::memcpy(out, r->data + r->at, n);
  r->at += n;
}

void OnPngError(png_structp png, png_const_charp message) {
  std::strncpy(static_cast<char*>(png_get_error_ptr(png)), message, 255);
  png_longjmp(png, 1);
}

void IgnorePngWarning(png_structp, png_const_charp) {}

cv::Mat DecodePng(const unsigned char* data, size_t size, bool grey, const std::string& where) {
  char message[256] = {};
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, message, OnPngError, IgnorePngWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    Fail(where, "", "out of memory decoding PNG");
  }
  PngReader reader{data, size, 0};
  cv::Mat image;
  std::vector<png_bytep> rows;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    Fail(where, "", std::string("corrupt PNG (") + message + ")");
  }
  png_set_read_fn(png, &reader, ReadPngBytes);
  png_read_info(png, info);
  if (TooLarge(png_get_image_width(png, info), png_get_image_height(png, info))) {
    const uint64_t width = png_get_image_width(png, info);
    const uint64_t height = png_get_image_height(png, info);
    png_destroy_read_struct(&png, &info, nullptr);
    FailTooLarge(where, "PNG", width, height);
  }
  const int color_type = png_get_color_type(png, info);
  const int bit_depth = png_get_bit_depth(png, info);
  // The transforms cv::imread applies for 8-bit grey or colour.
  if (bit_depth == 16) png_set_strip_16(png);
  png_set_strip_alpha(png);
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((color_type & PNG_COLOR_MASK_COLOR) == 0 && bit_depth < 8)
    png_set_expand_gray_1_2_4_to_8(png);
  const bool colour_source = (color_type & PNG_COLOR_MASK_COLOR) != 0;
  if (colour_source && !grey) {
    png_set_bgr(png);
  } else if (!grey) {
    png_set_gray_to_rgb(png);
  } else if (colour_source) {
    png_set_rgb_to_gray(png, 1, 0.299, 0.587);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const int width = static_cast<int>(png_get_image_width(png, info));
  const int height = static_cast<int>(png_get_image_height(png, info));
  const int channels = png_get_channels(png, info);
  if (channels != (grey ? 1 : 3)) png_error(png, "unexpected channel count after conversion");
  image.create(height, width, CV_8UC(channels));
  rows.resize(static_cast<size_t>(height));
  for (int r = 0; r < height; ++r) rows[static_cast<size_t>(r)] = image.ptr<unsigned char>(r);
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return image;
}

void WritePngBytes(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<unsigned char>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}

void FlushPng(png_structp) {}

std::vector<unsigned char> EncodePng(const cv::Mat& image) {
  std::vector<unsigned char> out;
  char message[256] = {};
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, message, OnPngError, IgnorePngWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    Fail("PNG", "", "out of memory encoding");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    Fail("PNG", "", std::string("cannot encode (") + message + ")");
  }
  png_set_write_fn(png, &out, WritePngBytes, FlushPng);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.cols),
               static_cast<png_uint_32>(image.rows), 8,
               image.channels() == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // Level 1 with run-length matching and the "up" filter: on our overlays as fast as the
  // fastest setting and smaller than OpenCV's default.
  png_set_filter(png, 0, PNG_FILTER_UP);
  png_set_compression_level(png, 1);
  png_set_compression_strategy(png, 3);  // Z_RLE
  if (image.channels() == 3) png_set_bgr(png);
  png_write_info(png, info);
  for (int r = 0; r < image.rows; ++r)
    png_write_row(png, const_cast<png_bytep>(image.ptr<unsigned char>(r)));
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return out;
}

std::vector<unsigned char> EncodeJpeg(const cv::Mat& image, int quality) {
  jpeg_compress_struct info;
  JpegError error;
  info.err = jpeg_std_error(&error.manager);
  error.manager.error_exit = OnJpegError;
  error.manager.output_message = IgnoreJpegMessage;
  unsigned char* buffer = nullptr;
  unsigned long bytes = 0;
  if (setjmp(error.jump)) {
    jpeg_destroy_compress(&info);
    std::free(buffer);
    Fail("JPEG", "", std::string("cannot encode (") + error.message + ")");
  }
  jpeg_create_compress(&info);
  jpeg_mem_dest(&info, &buffer, &bytes);
  info.image_width = static_cast<JDIMENSION>(image.cols);
  info.image_height = static_cast<JDIMENSION>(image.rows);
  info.input_components = image.channels();
  info.in_color_space = image.channels() == 1 ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_set_defaults(&info);
  jpeg_set_quality(&info, quality, TRUE);
  jpeg_start_compress(&info, TRUE);
  while (info.next_scanline < info.image_height) {
    JSAMPROW row =
        const_cast<JSAMPROW>(image.ptr<unsigned char>(static_cast<int>(info.next_scanline)));
    jpeg_write_scanlines(&info, &row, 1);
  }
  jpeg_finish_compress(&info);
  jpeg_destroy_compress(&info);
  std::vector<unsigned char> out(buffer, buffer + bytes);
  std::free(buffer);
  return out;
}

void IgnoreTiffMessage(const char*, const char*, va_list) {}

// TIFF, from a file only (photos; textures are JPEG or PNG): libtiff's RGBA reader, which
// covers the common layouts, then BGR or grey as cv::cvtColor makes it.
cv::Mat ReadTiff(const std::filesystem::path& path, bool grey) {
  TIFFSetErrorHandler(IgnoreTiffMessage);
  TIFFSetWarningHandler(IgnoreTiffMessage);
  TIFF* tif = TIFFOpen(path.c_str(), "r");
  if (!tif) Fail(path.string(), "", "corrupt TIFF (cannot open)");
  uint32_t width = 0, height = 0;
  TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &width);
  TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &height);
  if (width == 0 || height == 0 || width > 65535 || height > 65535) {
    TIFFClose(tif);
    Fail(path.string(), "",
         "TIFF of " + std::to_string(width) + "x" + std::to_string(height) +
             " pixels, expected 1 to 65535 per side");
  }
  if (TooLarge(width, height)) {
    TIFFClose(tif);
    FailTooLarge(path.string(), "TIFF", width, height);
  }
  cv::Mat rgba(static_cast<int>(height), static_cast<int>(width), CV_8UC4);
  const int ok =
      TIFFReadRGBAImageOriented(tif, width, height, rgba.ptr<uint32_t>(), ORIENTATION_TOPLEFT, 0);
  TIFFClose(tif);
  if (!ok) Fail(path.string(), "", "corrupt or unsupported TIFF");
  cv::Mat out;
  cv::cvtColor(rgba, out, grey ? cv::COLOR_RGBA2GRAY : cv::COLOR_RGBA2BGR);
  return out;
}

}  // namespace

ImageFormat DetectImageFormat(const unsigned char* data, size_t size, const std::string& where) {
  if (size >= 3 && data[0] == 0xff && data[1] == 0xd8 && data[2] == 0xff) return ImageFormat::kJpeg;
  if (size >= 8 && std::memcmp(data, "\x89PNG\r\n\x1a\n", 8) == 0) return ImageFormat::kPng;
  Fail(where, "",
       size == 0 ? "empty file, expected a JPEG, PNG or TIFF image"
                 : "not a JPEG, PNG or TIFF image (the formats defrecon reads)");
}

cv::Mat DecodeImage(const unsigned char* data, size_t size, bool grey, const std::string& where) {
  const cv::Mat image = DetectImageFormat(data, size, where) == ImageFormat::kJpeg
                            ? DecodeJpeg(data, size, grey, where)
                            : DecodePng(data, size, grey, where);
  if (image.empty()) Fail(where, "", "the image has no pixels");
  return image;
}

cv::Mat ReadImage(const std::filesystem::path& path, bool grey) {
  if (!std::filesystem::exists(path)) Fail(path.string(), "", "no such image file");
  const std::vector<unsigned char> bytes = ReadBinaryFile(path);
  if (bytes.size() >= 4 &&
      (std::memcmp(bytes.data(), "II*\0", 4) == 0 || std::memcmp(bytes.data(), "MM\0*", 4) == 0))
    return ReadTiff(path, grey);
  return DecodeImage(bytes.data(), bytes.size(), grey, path.string());
}

std::vector<unsigned char> EncodeImage(const cv::Mat& image, ImageFormat format, int jpeg_quality) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    Fail("image", "", "expected a non-empty 8-bit grey or BGR image to encode");
  return format == ImageFormat::kJpeg ? EncodeJpeg(image, jpeg_quality) : EncodePng(image);
}

void WriteImage(const std::filesystem::path& path, const cv::Mat& image, int jpeg_quality) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  ImageFormat format = ImageFormat::kPng;
  if (ext == ".jpg" || ext == ".jpeg") {
    format = ImageFormat::kJpeg;
  } else if (ext != ".png") {
    Fail(path.string(), "", "cannot write images of type '" + ext + "' (expected .png or .jpg)");
  }
  const std::vector<unsigned char> bytes = EncodeImage(image, format, jpeg_quality);
  WriteFileAtomic(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace defrecon
