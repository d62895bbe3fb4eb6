#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "geometry/camera.h"
#include "results/surface.h"

namespace defrecon {

// One textured surface to draw. The texture covers the template rectangle [0,W] x [0,H] mm
// edge to edge: texture pixel (x, y) (centre at integers) is template point
// ((x + 0.5) W / cols, (y + 0.5) H / rows), as in a rectified sheet photo.
struct RenderItem {
  const SurfaceModel* surface = nullptr;
  RigidPose pose;
  cv::Mat texture;                                   // CV_32FC3, BGR, 0..255
  cv::Vec3f back_colour = cv::Vec3f(200, 200, 200);  // the plain back side of a sheet
  uint8_t id = 1;                                    // its value in the id mask
};

struct RenderOptions {
  int supersampling = 3;  // S x S samples per pixel, box-filtered
  // Lambertian shading: ambient + (1 - ambient) max(0, n . -light), light in the camera frame.
  double ambient = 1.0;  // 1: no shading
  Eigen::Vector3d light_direction = Eigen::Vector3d(0, 0, 1);
  double max_triangle_px = 3.0;  // tessellation: projected grid step at most this
  double visibility_px = 512;    // visibility mask: this many cells on the template's long side
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

struct Rendering {
  cv::Mat image;    // CV_32FC3, before the sensor model
  cv::Mat id_mask;  // CV_8U, the id covering most of each pixel's samples, 0 = background
  // Per item: visibility over the template (255 seen), its scale and the seen fraction.
  std::vector<cv::Mat> visibility;
  std::vector<double> visibility_mm_per_px;
  std::vector<double> visible_fraction;
};

// Rasterizes each surface as a fine mesh (its projected grid step below max_triangle_px, so
// the chord error is far below a pixel) with a z-buffer over S x S samples per pixel;
// texture coordinates are interpolated perspective-correctly at every sample and the texture
// is sampled bilinearly. Visibility of template points is decided exactly per point by a
// depth test against every triangle covering its projection, not from the sample grid.
// `background` is CV_32FC3 of the camera's size.
Rendering Render(const Camera& camera, const std::vector<RenderItem>& items,
                 const cv::Mat& background, const RenderOptions& options);

// Sensor model: out = gain * in + bias + N(0, noise_sigma), rounded to 8 bits; the noise is
// seeded by `seed` alone.
cv::Mat ApplySensor(const cv::Mat& image, double gain, double bias, double noise_sigma,
                    uint64_t seed);

// Bilinear lookup with clamped borders (centres at integers) in a CV_32FC3 image.
cv::Vec3f SampleBilinear(const cv::Mat& image, double x, double y);

// A CV_32FC3 copy of an 8-bit image (grey images become BGR).
cv::Mat ToFloatBgr(const cv::Mat& image);

}  // namespace defrecon
