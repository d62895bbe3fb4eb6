#pragma once

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace defrecon {

// The image formats defrecon reads and writes: JPEG and PNG (and TIFF photos, read only), as
// 8-bit grey or BGR matrices (OpenCV's layout). Reading gives what cv::imread gives for JPEG
// and PNG: JPEG colour
// converted by libjpeg, grey from the luma; PNG palettes expanded, 16 bits cut to 8, alpha
// dropped, colour to grey with weights 0.299 / 0.587 / 0.114; a JPEG's EXIF orientation
// applied.
enum class ImageFormat { kJpeg, kPng };

// Fails naming the file: missing, not JPEG, PNG or TIFF, or corrupt.
cv::Mat ReadImage(const std::filesystem::path& path, bool grey);
// `where` names the bytes in messages.
cv::Mat DecodeImage(const unsigned char* data, size_t size, bool grey, const std::string& where);
// The format of encoded bytes (JPEG or PNG), from their signature; fails naming `where` for
// anything else.
ImageFormat DetectImageFormat(const unsigned char* data, size_t size, const std::string& where);

// 8-bit grey or BGR. PNG: fast deflate (level 1, "up" filter); JPEG at `jpeg_quality`.
std::vector<unsigned char> EncodeImage(const cv::Mat& image, ImageFormat format,
                                       int jpeg_quality = 95);
// By the extension (.png, .jpg, .jpeg), atomically (temporary sibling, then rename).
void WriteImage(const std::filesystem::path& path, const cv::Mat& image, int jpeg_quality = 95);

}  // namespace defrecon
