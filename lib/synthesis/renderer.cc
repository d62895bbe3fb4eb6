#include "synthesis/renderer.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>

#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {

namespace {

constexpr int kTile = 8;         // pixels per side of a raster tile
constexpr double kNearMm = 1.0;  // triangles closer than this are dropped

struct ScreenVertex {
  double x, y;   // pixels
  double inv_z;  // 1 / depth
  double u, v;   // template mm
};

struct Triangle {
  ScreenVertex p[3];
  int item;
  bool front;       // the sheet's front side faces the camera
  double inv_area;  // 1 / twice the signed screen area
};

struct Scene {
  std::vector<Triangle> triangles;
  int tiles_x = 0, tiles_y = 0;
  std::vector<std::vector<int>> tiles;  // triangle indices per tile
};

double Edge(double ax, double ay, double bx, double by, double px, double py) {
  return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
}

// Tessellation step count along u and v so the projected grid step is below max_px.
Eigen::Vector2i GridSize(const Camera& camera, const RenderItem& item, double max_px) {
  constexpr int kProbe = 16;
  const Eigen::Vector2d size = item.surface->size_mm();
  double px_per_mm_u = 0, px_per_mm_v = 0;
  auto project = [&](double u, double v) {
    return Project(camera, item.pose.Apply(item.surface->Point({u, v})));
  };
  for (int i = 0; i <= kProbe; ++i)
    for (int j = 0; j <= kProbe; ++j) {
      const double u = size.x() * i / kProbe, v = size.y() * j / kProbe;
      const double du = 1e-2 * size.x() / kProbe, dv = 1e-2 * size.y() / kProbe;
      const Eigen::Vector2d p = project(u, v);
      px_per_mm_u = std::max(px_per_mm_u, (project(u + du, v) - p).norm() / du);
      px_per_mm_v = std::max(px_per_mm_v, (project(u, v + dv) - p).norm() / dv);
    }
  // A cap keeps a degenerate pose (object at the camera) from exhausting memory.
  constexpr int kMaxCells = 2000;
  return {std::clamp(static_cast<int>(std::ceil(size.x() * px_per_mm_u / max_px)), 1, kMaxCells),
          std::clamp(static_cast<int>(std::ceil(size.y() * px_per_mm_v / max_px)), 1, kMaxCells)};
}

Scene BuildScene(const Camera& camera, const std::vector<RenderItem>& items,
                 const RenderOptions& options) {
  Scene scene;
  for (size_t k = 0; k < items.size(); ++k) {
    const RenderItem& item = items[k];
    if (!item.surface) Fail("", "render item", "has no surface");
    const Eigen::Vector2i n = GridSize(camera, item, options.max_triangle_px);
    const Eigen::Vector2d size = item.surface->size_mm();
    std::vector<ScreenVertex> grid((n.x() + 1) * (n.y() + 1));
    std::vector<char> ok(grid.size());
    tbb::parallel_for(0, n.y() + 1, [&](int j) {
      for (int i = 0; i <= n.x(); ++i) {
        const Eigen::Vector2d uv(size.x() * i / n.x(), size.y() * j / n.y());
        const Eigen::Vector3d X = item.pose.Apply(item.surface->Point(uv));
        const size_t idx = static_cast<size_t>(j) * (n.x() + 1) + i;
        ok[idx] = X.z() > kNearMm;
        const Eigen::Vector2d p = Project(camera, X);
        grid[idx] = {p.x(), p.y(), 1.0 / X.z(), uv.x(), uv.y()};
      }
    });
    auto add = [&](size_t a, size_t b, size_t c) {
      if (!ok[a] || !ok[b] || !ok[c]) return;
      Triangle t{{grid[a], grid[b], grid[c]}, static_cast<int>(k), true, 0.0};
      const double area = Edge(t.p[0].x, t.p[0].y, t.p[1].x, t.p[1].y, t.p[2].x, t.p[2].y);
      if (area == 0) return;
      t.inv_area = 1.0 / area;
      // (a, b, c) turn clockwise in (u, v) with v down, as the front side does on screen.
      t.front = area > 0;
      scene.triangles.push_back(t);
    };
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) {
        const size_t a = static_cast<size_t>(j) * (n.x() + 1) + i, b = a + 1, c = a + (n.x() + 1),
                     d = c + 1;
        add(a, b, d);
        add(a, d, c);
      }
  }
  scene.tiles_x = (camera.width + kTile - 1) / kTile;
  scene.tiles_y = (camera.height + kTile - 1) / kTile;
  scene.tiles.assign(static_cast<size_t>(scene.tiles_x) * scene.tiles_y, {});
  for (size_t t = 0; t < scene.triangles.size(); ++t) {
    const Triangle& tri = scene.triangles[t];
    double x0 = tri.p[0].x, x1 = x0, y0 = tri.p[0].y, y1 = y0;
    for (const ScreenVertex& v : tri.p) {
      x0 = std::min(x0, v.x), x1 = std::max(x1, v.x);
      y0 = std::min(y0, v.y), y1 = std::max(y1, v.y);
    }
    // Pixel (x, y) covers [x - 0.5, x + 0.5).
    const int tx0 = std::max(0, static_cast<int>(std::floor((x0 + 0.5) / kTile)));
    const int tx1 = std::min(scene.tiles_x - 1, static_cast<int>(std::floor((x1 + 0.5) / kTile)));
    const int ty0 = std::max(0, static_cast<int>(std::floor((y0 + 0.5) / kTile)));
    const int ty1 = std::min(scene.tiles_y - 1, static_cast<int>(std::floor((y1 + 0.5) / kTile)));
    for (int ty = ty0; ty <= ty1; ++ty)
      for (int tx = tx0; tx <= tx1; ++tx)
        scene.tiles[static_cast<size_t>(ty) * scene.tiles_x + tx].push_back(static_cast<int>(t));
  }
  return scene;
}

// Screen barycentrics of (x, y) in the triangle, or false when outside (edges included).
bool Inside(const Triangle& t, double x, double y, double* b) {
  const ScreenVertex &a = t.p[0], &c1 = t.p[1], &c2 = t.p[2];
  const double w0 = Edge(c1.x, c1.y, c2.x, c2.y, x, y) * t.inv_area;
  const double w1 = Edge(c2.x, c2.y, a.x, a.y, x, y) * t.inv_area;
  const double w2 = 1.0 - w0 - w1;
  constexpr double kTol = -1e-9;
  if (w0 < kTol || w1 < kTol || w2 < kTol) return false;
  b[0] = w0, b[1] = w1, b[2] = w2;
  return true;
}

double Shade(const RenderOptions& o, const Eigen::Vector3d& facing_normal) {
  if (o.ambient >= 1.0) return 1.0;
  const double lambert = std::max(0.0, -facing_normal.dot(o.light_direction.normalized()));
  return o.ambient + (1.0 - o.ambient) * lambert;
}

}  // namespace

cv::Vec3f SampleBilinear(const cv::Mat& image, double x, double y) {
  x = std::clamp(x, 0.0, image.cols - 1.0);
  y = std::clamp(y, 0.0, image.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), image.cols - 2 < 0 ? 0 : image.cols - 2);
  const int y0 = std::min(static_cast<int>(y), image.rows - 2 < 0 ? 0 : image.rows - 2);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const cv::Vec3f& a = image.at<cv::Vec3f>(y0, x0);
  const cv::Vec3f& b = image.at<cv::Vec3f>(y0, x1);
  const cv::Vec3f& c = image.at<cv::Vec3f>(y1, x0);
  const cv::Vec3f& d = image.at<cv::Vec3f>(y1, x1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}

cv::Mat ToFloatBgr(const cv::Mat& image) {
  cv::Mat bgr = image;
  if (image.channels() == 1) cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  if (image.channels() == 4) cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  cv::Mat out;
  bgr.convertTo(out, CV_32FC3, image.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
  return out;
}

void RenderOptions::Check() const {
  CheckAtLeast("RenderOptions", "supersampling", supersampling, 1);
  CheckInRange("RenderOptions", "ambient", ambient, 0, 1);
  CheckOption(light_direction.allFinite() && light_direction.norm() > 0, "RenderOptions",
              "light_direction", "a non-zero direction of norm", light_direction.norm());
  CheckPositive("RenderOptions", "max_triangle_px", max_triangle_px);
  CheckAtLeast("RenderOptions", "visibility_px", visibility_px, 1);
}

Rendering Render(const Camera& camera, const std::vector<RenderItem>& items,
                 const cv::Mat& background, const RenderOptions& options) {
  options.Check();
  if (background.type() != CV_32FC3 || background.cols != camera.width ||
      background.rows != camera.height)
    Fail("", "background", "expected a CV_32FC3 image of the camera's size");
  const int S = std::max(1, options.supersampling);
  const Scene scene = BuildScene(camera, items, options);
  Rendering out;
  out.image.create(camera.height, camera.width, CV_32FC3);
  out.id_mask.create(camera.height, camera.width, CV_8U);

  tbb::parallel_for(0, scene.tiles_x * scene.tiles_y, [&](int tile) {
    const int tx = tile % scene.tiles_x, ty = tile / scene.tiles_x;
    const int px0 = tx * kTile, py0 = ty * kTile;
    const int pw = std::min(kTile, camera.width - px0), ph = std::min(kTile, camera.height - py0);
    const int sw = pw * S, sh = ph * S;
    std::vector<double> depth(static_cast<size_t>(sw) * sh,
                              std::numeric_limits<double>::infinity());
    std::vector<int> hit(depth.size(), -1);
    std::vector<std::array<double, 3>> bary(depth.size());
    // Sample (i, j) of pixel (x, y) sits at x - 0.5 + (i + 0.5) / S.
    auto sample_x = [&](int sx) { return px0 - 0.5 + (sx + 0.5) / S; };
    auto sample_y = [&](int sy) { return py0 - 0.5 + (sy + 0.5) / S; };
    for (int t : scene.tiles[tile]) {
      const Triangle& tri = scene.triangles[t];
      double x0 = tri.p[0].x, x1 = x0, y0 = tri.p[0].y, y1 = y0;
      for (const ScreenVertex& v : tri.p) {
        x0 = std::min(x0, v.x), x1 = std::max(x1, v.x);
        y0 = std::min(y0, v.y), y1 = std::max(y1, v.y);
      }
      const int sx0 = std::max(0, static_cast<int>(std::ceil((x0 - px0 + 0.5) * S - 0.5)));
      const int sx1 = std::min(sw - 1, static_cast<int>(std::floor((x1 - px0 + 0.5) * S - 0.5)));
      const int sy0 = std::max(0, static_cast<int>(std::ceil((y0 - py0 + 0.5) * S - 0.5)));
      const int sy1 = std::min(sh - 1, static_cast<int>(std::floor((y1 - py0 + 0.5) * S - 0.5)));
      for (int sy = sy0; sy <= sy1; ++sy)
        for (int sx = sx0; sx <= sx1; ++sx) {
          double b[3];
          if (!Inside(tri, sample_x(sx), sample_y(sy), b)) continue;
          const double inv_z =
              b[0] * tri.p[0].inv_z + b[1] * tri.p[1].inv_z + b[2] * tri.p[2].inv_z;
          const double z = 1.0 / inv_z;
          const size_t s = static_cast<size_t>(sy) * sw + sx;
          if (z < depth[s]) {
            depth[s] = z;
            hit[s] = t;
            bary[s] = {b[0], b[1], b[2]};
          }
        }
    }
    for (int y = 0; y < ph; ++y)
      for (int x = 0; x < pw; ++x) {
        cv::Vec3f sum(0, 0, 0);
        int votes[256] = {0};
        for (int j = 0; j < S; ++j)
          for (int i = 0; i < S; ++i) {
            const size_t s = static_cast<size_t>(y * S + j) * sw + (x * S + i);
            if (hit[s] < 0) {
              sum += background.at<cv::Vec3f>(py0 + y, px0 + x);
              ++votes[0];
              continue;
            }
            const Triangle& tri = scene.triangles[hit[s]];
            const RenderItem& item = items[tri.item];
            // Perspective-correct template coordinates.
            double inv_z = 0, u = 0, v = 0;
            for (int k = 0; k < 3; ++k) {
              inv_z += bary[s][k] * tri.p[k].inv_z;
              u += bary[s][k] * tri.p[k].u * tri.p[k].inv_z;
              v += bary[s][k] * tri.p[k].v * tri.p[k].inv_z;
            }
            u /= inv_z, v /= inv_z;
            const Eigen::Vector3d normal = item.pose.R * item.surface->Normal({u, v});
            if (tri.front) {
              const Eigen::Vector2d size = item.surface->size_mm();
              const cv::Vec3f albedo =
                  SampleBilinear(item.texture, u * item.texture.cols / size.x() - 0.5,
                                 v * item.texture.rows / size.y() - 0.5);
              sum += albedo * static_cast<float>(Shade(options, normal));
            } else {
              sum += item.back_colour * static_cast<float>(Shade(options, -normal));
            }
            ++votes[item.id];
          }
        out.image.at<cv::Vec3f>(py0 + y, px0 + x) = sum / static_cast<float>(S * S);
        int best = 0;
        for (int k = 1; k < 256; ++k)
          if (votes[k] > votes[best]) best = k;
        out.id_mask.at<uint8_t>(py0 + y, px0 + x) = static_cast<uint8_t>(best);
      }
  });

  // Visibility of template points: front side towards the camera, inside the image, and no
  // triangle in front of it along its ray (depth tolerance well above the chord error).
  for (size_t k = 0; k < items.size(); ++k) {
    const RenderItem& item = items[k];
    const Eigen::Vector2d size = item.surface->size_mm();
    const double mm_per_px = size.maxCoeff() / options.visibility_px;
    const int cols = static_cast<int>(std::ceil(size.x() / mm_per_px - 1e-9));
    const int rows = static_cast<int>(std::ceil(size.y() / mm_per_px - 1e-9));
    cv::Mat vis(rows, cols, CV_8U, cv::Scalar(0));
    tbb::parallel_for(0, rows, [&](int j) {
      for (int i = 0; i < cols; ++i) {
        const Eigen::Vector2d uv = Eigen::Vector2d(i + 0.5, j + 0.5) * mm_per_px;
        if (uv.x() > size.x() || uv.y() > size.y()) continue;
        const Eigen::Vector3d X = item.pose.Apply(item.surface->Point(uv));
        if (X.z() <= kNearMm) continue;
        if ((item.pose.R * item.surface->Normal(uv)).dot(X) >= 0) continue;
        const Eigen::Vector2d p = Project(camera, X);
        if (!(p.x() >= -0.5 && p.y() >= -0.5 && p.x() < camera.width - 0.5 &&
              p.y() < camera.height - 0.5))
          continue;
        const int tx = static_cast<int>((p.x() + 0.5) / kTile);
        const int ty = static_cast<int>((p.y() + 0.5) / kTile);
        const double tolerance = 0.2 + 1e-3 * X.z();
        bool occluded = false;
        for (int t : scene.tiles[static_cast<size_t>(ty) * scene.tiles_x + tx]) {
          const Triangle& tri = scene.triangles[t];
          double b[3];
          if (!Inside(tri, p.x(), p.y(), b)) continue;
          const double inv_z =
              b[0] * tri.p[0].inv_z + b[1] * tri.p[1].inv_z + b[2] * tri.p[2].inv_z;
          if (1.0 / inv_z < X.z() - tolerance) {
            occluded = true;
            break;
          }
        }
        if (!occluded) vis.at<uint8_t>(j, i) = 255;
      }
    });
    out.visibility.push_back(vis);
    out.visibility_mm_per_px.push_back(mm_per_px);
    // Cells on the template's far edges are partly outside it; weigh them by their area.
    double seen = 0;
    for (int j = 0; j < rows; ++j)
      for (int i = 0; i < cols; ++i)
        if (vis.at<uint8_t>(j, i)) {
          const double w = std::min(mm_per_px, size.x() - i * mm_per_px);
          const double h = std::min(mm_per_px, size.y() - j * mm_per_px);
          seen += w * h;
        }
    out.visible_fraction.push_back(seen / (size.x() * size.y()));
  }
  return out;
}

cv::Mat ApplySensor(const cv::Mat& image, double gain, double bias, double noise_sigma,
                    uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_sigma > 0 ? noise_sigma : 1.0);
  cv::Mat out(image.size(), CV_8UC3);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3f& in = image.at<cv::Vec3f>(y, x);
      cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) {
        const double n = noise_sigma > 0 ? noise(rng) : 0.0;
        o[c] = cv::saturate_cast<uint8_t>(gain * in[c] + bias + n);
      }
    }
  return out;
}

}  // namespace defrecon
