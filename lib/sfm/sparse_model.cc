#include "sfm/sparse_model.h"

#include <fstream>
#include <sstream>

#include "util/error.h"

namespace defrecon {
namespace {

// Calls `line_fn(stream, line_number)` for every non-comment, non-empty line.
template <typename Fn>
void ForEachLine(const std::filesystem::path& file, Fn line_fn) {
  std::ifstream in(file);
  if (!in) Fail(file.string(), "", "cannot open (not a COLMAP TXT model?)");
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    line_fn(s, number, line);
  }
}

[[noreturn]] void BadLine(const std::filesystem::path& file, int number, const std::string& what) {
  Fail(file.string() + ":" + std::to_string(number), "", what);
}

}  // namespace

double SparseCamera::FocalLength() const {
  if (params.empty()) return 0;
  if (model == "PINHOLE" || model == "OPENCV") return 0.5 * (params[0] + params[1]);
  return params[0];
}

size_t SparseModel::NumObservations() const {
  size_t n = 0;
  for (const SparsePoint& p : points) n += p.track.size();
  return n;
}

double SparseModel::MeanReprojectionError() const {
  double sum = 0;
  size_t n = 0;
  for (const SparsePoint& p : points) {
    sum += p.error_px * static_cast<double>(p.track.size());
    n += p.track.size();
  }
  return n ? sum / static_cast<double>(n) : 0.0;
}

SparseModel ReadSparseModelText(const std::filesystem::path& dir) {
  SparseModel model;
  const auto cameras_file = dir / "cameras.txt";
  ForEachLine(cameras_file, [&](std::istringstream& s, int number, const std::string&) {
    int id = 0;
    SparseCamera c;
    if (!(s >> id >> c.model >> c.width >> c.height))
      BadLine(cameras_file, number, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
    double v = 0;
    while (s >> v) c.params.push_back(v);
    if (c.params.empty()) BadLine(cameras_file, number, "camera without parameters");
    model.cameras[id] = std::move(c);
  });
  const auto images_file = dir / "images.txt";
  // Images take two lines: the pose, then the 2D points (skipped: points3D.txt has the tracks).
  bool pose_line = true;
  ForEachLine(images_file, [&](std::istringstream& s, int number, const std::string&) {
    (void)number;
    if (!pose_line) {
      pose_line = true;
      return;
    }
    pose_line = false;
    int id = 0;
    double qw, qx, qy, qz, tx, ty, tz;
    SparseImage image;
    if (!(s >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> image.camera_id >> image.name))
      BadLine(images_file, number, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
    if (!model.cameras.count(image.camera_id))
      BadLine(images_file, number, "unknown camera " + std::to_string(image.camera_id));
    image.world_to_camera_rotation = Eigen::Quaterniond(qw, qx, qy, qz).normalized();
    image.world_to_camera_translation = {tx, ty, tz};
    model.images[id] = std::move(image);
  });
  const auto points_file = dir / "points3D.txt";
  ForEachLine(points_file, [&](std::istringstream& s, int number, const std::string&) {
    SparsePoint p;
    int r, g, b;
    if (!(s >> p.id >> p.position.x() >> p.position.y() >> p.position.z() >> r >> g >> b >>
          p.error_px))
      BadLine(points_file, number, "expected POINT3D_ID X Y Z R G B ERROR TRACK[]");
    TrackElement t;
    while (s >> t.image_id >> t.point2d) {
      if (!model.images.count(t.image_id))
        BadLine(points_file, number, "track refers to unknown image " + std::to_string(t.image_id));
      p.track.push_back(t);
    }
    if (p.track.empty()) BadLine(points_file, number, "point without a track");
    model.points.push_back(std::move(p));
  });
  return model;
}

}  // namespace defrecon
