#include "geometry/camera.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

// OpenCV's YAML and XML parsers (4.6) are not safe on malformed files: fuzz_camera found one
// crashing on "<?xml YAonML=" and others looping forever (on a NUL byte, on a '-' line after a
// "..."). Calibration files are small and regular, so they are held to the layout OpenCV
// writes before OpenCV parses them: text, then YAML line by line or XML tag by tag.
using Refuse = std::function<void(const std::string& what)>;

bool IsNameChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

void CheckText(const std::string& text, const std::string& where) {
  int line = 1;
  for (const unsigned char c : text) {
    if (c == '\n') ++line;
    if (c < 0x20 && c != '\n' && c != '\r' && c != '\t')
      Fail(where, "line " + std::to_string(line),
           "expected text, got the control character " + std::to_string(c));
  }
}

// A YAML scalar: a quoted string, or a number or word.
void CheckScalar(const std::string& v, const Refuse& refuse) {
  if (v[0] == '"' || v[0] == '\'') {
    if (v.size() < 2 || v.back() != v[0] || v.find_first_of("\"'\\", 1) != v.size() - 1)
      refuse("expected a quoted string");
    return;
  }
  for (const char c : v)
    if (!(IsNameChar(c) || c == '.' || c == '+' || c == '-' || c == ' '))
      refuse("expected a number, a word or a quoted string");
  if (v[0] == '-' && v.size() > 1 && v[1] == ' ') refuse("expected a number, not a list item");
}

// The rest of a YAML flow sequence of numbers and quoted strings; true when it ends here.
bool CheckSequence(const std::string& s, const Refuse& refuse) {
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == ']') {
      if (s.find_first_not_of(' ', i + 1) != std::string::npos)
        refuse("expected nothing after ']'");
      return true;
    }
    if (s[i] == '"') {
      const size_t end = s.find('"', i + 1);
      if (end == std::string::npos || s.find('\\', i) < end) refuse("expected a quoted string");
      i = end;
    } else if (!(IsNameChar(s[i]) || std::strchr(".+-, ", s[i]))) {
      refuse("expected numbers in the sequence");
    }
  }
  return false;
}

// %YAML:1.0, ---, then "key: value" at column 0, a matrix's "key: value" indented below its
// "key: !!opencv-matrix", values scalars or [sequences] over one line or more, # comments.
void CheckYaml(const std::string& text, const std::string& where) {
  std::istringstream lines(text);
  std::string line;
  bool header = true, in_matrix = false, in_sequence = false;
  for (int n = 1; std::getline(lines, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const Refuse refuse = [&](const std::string& what) {
      Fail(where, "line " + std::to_string(n), what + " (the layout OpenCV writes)");
    };
    const size_t indent = line.find_first_not_of(' ');
    if (indent == std::string::npos || line[indent] == '#') continue;
    if (in_sequence) {
      in_sequence = !CheckSequence(line.substr(indent), refuse);
      continue;
    }
    if (header && line.compare(0, 5, "%YAML") == 0) continue;
    if (header && line.compare(0, 3, "---") == 0) {
      if (line.find_first_not_of(' ', 3) != std::string::npos) refuse("expected nothing after ---");
      header = false;
      continue;
    }
    header = false;
    if (indent > 0 && !in_matrix) refuse("expected a key at column 0");
    if (indent == 0) in_matrix = false;
    size_t colon = indent;
    while (colon < line.size() && IsNameChar(line[colon])) ++colon;
    if (colon == indent || colon == line.size() || line[colon] != ':' ||
        (colon + 1 < line.size() && line[colon + 1] != ' '))
      refuse("expected \"key: value\"");
    const size_t start = line.find_first_not_of(' ', colon + 1);
    if (start == std::string::npos) refuse("expected a value after the key");
    const std::string value = line.substr(start, line.find_last_not_of(' ') + 1 - start);
    if (indent == 0 && (value == "!!opencv-matrix" || value == "!!opencv-nd-matrix")) {
      in_matrix = true;
    } else if (value[0] == '[') {
      in_sequence = !CheckSequence(value.substr(1), refuse);
    } else {
      CheckScalar(value, refuse);
    }
  }
  if (in_sequence) Fail(where, "", "a sequence [ is not closed (the layout OpenCV writes)");
}

// <?xml ...?>, then one element of elements at most three deep (<opencv_storage>, a key, a
// matrix's field), with name="value" attributes, text without entities, <!-- comments -->.
void CheckXml(const std::string& t, const std::string& where) {
  size_t i = 0;
  const Refuse refuse = [&](const std::string& what) {
    const auto line = std::count(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(i), '\n');
    Fail(where, "line " + std::to_string(line + 1), what + " (the layout OpenCV writes)");
  };
  const auto skip_space = [&] {
    while (i < t.size() && std::isspace(static_cast<unsigned char>(t[i]))) ++i;
  };
  const auto name = [&] {
    const size_t start = i;
    while (i < t.size() && IsNameChar(t[i])) ++i;
    if (i == start || std::isdigit(static_cast<unsigned char>(t[start])))
      refuse("expected a tag or attribute name");
    return t.substr(start, i - start);
  };
  const auto attributes = [&] {
    for (skip_space(); i < t.size() && IsNameChar(t[i]); skip_space()) {
      name();
      if (t.compare(i, 2, "=\"") != 0) refuse("expected =\"value\"");
      const size_t end = t.find('"', i + 2);
      if (end == std::string::npos || t.find_first_of("<&", i) < end)
        refuse("expected a quoted attribute value");
      i = end + 1;
    }
  };
  skip_space();
  if (t.compare(i, 5, "<?xml") != 0) refuse("expected <?xml ...?>");
  i += 5;
  attributes();
  if (t.compare(i, 2, "?>") != 0) refuse("expected ?>");
  i += 2;
  std::vector<std::string> open;
  bool root = false;
  for (;;) {
    const size_t tag = std::min(t.find('<', i), t.size());
    if (t.find('&', i) < tag) refuse("expected no entity");
    if (open.empty() && t.find_first_not_of(" \t\r\n", i) < tag) refuse("expected an element");
    if ((i = tag) == t.size()) break;
    if (t.compare(i, 4, "<!--") == 0) {
      const size_t end = t.find("-->", i + 4);
      if (end == std::string::npos) refuse("expected -->");
      i = end + 3;
    } else if (t.compare(i, 2, "</") == 0) {
      i += 2;
      if (open.empty() || name() != open.back()) refuse("expected the end of an open element");
      skip_space();
      if (t.compare(i, 1, ">") != 0) refuse("expected >");
      ++i;
      open.pop_back();
    } else {
      ++i;
      if (open.empty() && root) refuse("expected one root element");
      open.push_back(name());
      attributes();
      if (t.compare(i, 2, "/>") == 0) {
        open.pop_back();
        ++i;
      } else if (t.compare(i, 1, ">") != 0) {
        refuse("expected >");
      }
      ++i;
      if (open.size() > 3) refuse("expected elements at most three deep");
      root = true;
    }
  }
  if (!open.empty()) refuse("expected </" + open.back() + ">");
  if (!root) refuse("expected <opencv_storage>");
}

}  // namespace

Camera DefaultCamera(int width, int height) {
  Camera c;
  c.width = width;
  c.height = height;
  const double f = 1.2 * std::max(width, height);
  c.K << f, 0, 0.5 * width, 0, f, 0.5 * height, 0, 0, 1;
  c.source = "default";
  return c;
}

Camera ReadOpenCvCamera(const std::filesystem::path& path) {
  const std::string where = path.string();
  if (!fs::exists(path)) Fail(where, "", "no such file");
  const std::string text = ReadFile(path);
  CheckText(text, where);
  if (text.compare(0, 1, "<") == 0) {
    CheckXml(text, where);
  } else {
    CheckYaml(text, where);
  }
  cv::FileStorage fsr;
  try {
    fsr.open(path.string(), cv::FileStorage::READ);
  } catch (const std::exception&) {  // cv::Exception, or std::length_error from its parser
    Fail(where, "", "not an OpenCV YAML/XML file");
  }
  if (!fsr.isOpened()) Fail(where, "", "cannot open as an OpenCV YAML/XML file");
  // OpenCV throws on a node that is no matrix (no dt, data of another size...), and allocates
  // the rows x cols (or n-d sizes) a file gives before it compares them with the data: the
  // matrices of a calibration file are small (3x3, at most 14 coefficients).
  const auto read_matrix = [&](const char* field) {
    cv::Mat m;
    bool small = true, readable = true;
    try {
      const cv::FileNode node = fsr[field];
      if (node.isMap()) {
        std::vector<cv::FileNode> sizes = {node["rows"], node["cols"]};
        for (const cv::FileNode& size : node["sizes"]) sizes.push_back(size);
        small = sizes.size() <= 4;
        for (const cv::FileNode& n : sizes)
          small = small && (n.empty() ||
                            (n.isInt() && static_cast<int>(n) >= 0 && static_cast<int>(n) <= 16));
      }
      if (small) node >> m;
    } catch (const std::exception&) {
      readable = false;
    }
    if (!small) Fail(where, field, "expected a matrix of at most 16 x 16");
    if (!readable)
      Fail(where, field, "expected an OpenCV matrix (!!opencv-matrix with rows, cols, dt, data)");
    return m;
  };
  Camera c;
  cv::Mat k = read_matrix("camera_matrix"), d;
  if (k.rows != 3 || k.cols != 3 || k.channels() != 1)
    Fail(where, "camera_matrix", "expected a 3x3 matrix");
  k.convertTo(k, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) {
      c.K(r, col) = k.at<double>(r, col);
      if (!std::isfinite(c.K(r, col)))
        Fail(where, "camera_matrix",
             "entry (" + std::to_string(r) + ", " + std::to_string(col) + ") is " +
                 std::to_string(c.K(r, col)) + ", expected a finite number");
    }
  // A pinhole camera matrix: [fx s cx; 0 fy cy; 0 0 1], focal lengths in pixels.
  if (c.K(1, 0) != 0 || c.K(2, 0) != 0 || c.K(2, 1) != 0 || c.K(2, 2) != 1)
    Fail(where, "camera_matrix", "expected the form [fx s cx; 0 fy cy; 0 0 1]");
  if (!(c.K(0, 0) > 0 && c.K(1, 1) > 0 && c.K(0, 0) < 1e6 && c.K(1, 1) < 1e6))
    Fail(where, "camera_matrix", "expected 0 < fx, fy < 1e6 pixels");
  d = read_matrix("distortion_coefficients");
  if (!d.empty()) {
    d.convertTo(d, CV_64F);
    d = d.reshape(1, 1);
    if (d.cols != 4 && d.cols != 5 && d.cols != 8 && d.cols != 12 && d.cols != 14)
      Fail(where, "distortion_coefficients", "expected 4, 5, 8, 12 or 14 values");
    c.distortion.assign(d.begin<double>(), d.end<double>());
    for (size_t i = 0; i < c.distortion.size(); ++i)
      if (!std::isfinite(c.distortion[i]) || std::abs(c.distortion[i]) > 1e4)
        Fail(where, "distortion_coefficients[" + std::to_string(i) + "]",
             "is " + std::to_string(c.distortion[i]) +
                 ", expected a finite number of magnitude "
                 "below 1e4");
  }
  const cv::FileNode w = fsr["image_width"], h = fsr["image_height"];
  if (w.empty() || h.empty()) Fail(where, "image_width/image_height", "missing");
  if (!w.isInt() || !h.isInt()) Fail(where, "image_width/image_height", "expected integers");
  c.width = static_cast<int>(w);
  c.height = static_cast<int>(h);
  if (c.width <= 0 || c.height <= 0 || c.width > 65535 || c.height > 65535)
    Fail(where, "image_width/image_height", "expected 1 to 65535 pixels");
  c.source = where;
  return c;
}

void WriteOpenCvCamera(const std::filesystem::path& path, const Camera& camera) {
  WriteAtomic(path, [&](const fs::path& tmp) {
    cv::FileStorage out(tmp.string(), cv::FileStorage::WRITE);
    if (!out.isOpened()) Fail(tmp.string(), "", "cannot open for writing");
    out << "image_width" << camera.width;
    out << "image_height" << camera.height;
    cv::Mat k(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) k.at<double>(r, col) = camera.K(r, col);
    out << "camera_matrix" << k;
    std::vector<double> d = camera.distortion;
    if (d.empty()) d.assign(5, 0.0);
    out << "distortion_coefficients" << cv::Mat(d).reshape(1, 1);
    out.release();
  });
}

std::vector<std::filesystem::path> CameraFiles(const std::filesystem::path& image,
                                               const std::filesystem::path& override_path) {
  if (!override_path.empty()) return {override_path};
  std::vector<fs::path> found;
  for (const fs::path& p : {image.parent_path() / (image.stem().string() + ".camera.yml"),
                            image.parent_path() / "camera.yml"})
    if (fs::exists(p)) found.push_back(p);
  return found;
}

Camera ResolveCamera(const std::filesystem::path& image, int width, int height,
                     const std::filesystem::path& override_path, bool* is_default) {
  // The first file that applies wins.
  const std::vector<fs::path> files = CameraFiles(image, override_path);
  *is_default = files.empty();
  if (files.empty()) return DefaultCamera(width, height);
  Camera c = ReadOpenCvCamera(files.front());
  if (c.width != width || c.height != height) {
    Fail(files.front().string(), "image_width/image_height",
         "expected " + std::to_string(width) + "x" + std::to_string(height) + " to match " +
             image.string() + ", got " + std::to_string(c.width) + "x" + std::to_string(c.height));
  }
  return c;
}

namespace {

bool HasDistortion(const Camera& camera) {
  return std::any_of(camera.distortion.begin(), camera.distortion.end(),
                     [](double v) { return v != 0.0; });
}

cv::Mat CvMatrix(const Eigen::Matrix3d& K) {
  cv::Mat k(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) k.at<double>(r, col) = K(r, col);
  return k;
}

}  // namespace

std::vector<Eigen::Vector2d> UndistortPixels(const Camera& camera,
                                             const std::vector<Eigen::Vector2d>& pixels) {
  if (!HasDistortion(camera) || pixels.empty()) return pixels;
  std::vector<cv::Point2d> in(pixels.size()), out;
  for (size_t i = 0; i < pixels.size(); ++i) in[i] = {pixels[i].x(), pixels[i].y()};
  const cv::Mat k = CvMatrix(camera.K);
  cv::undistortPoints(in, out, k, camera.distortion, cv::noArray(), k);
  std::vector<Eigen::Vector2d> result(out.size());
  for (size_t i = 0; i < out.size(); ++i) result[i] = {out[i].x, out[i].y};
  return result;
}

cv::Mat UndistortImage(const Camera& camera, const cv::Mat& image) {
  if (!HasDistortion(camera)) return image;
  cv::Mat out;
  cv::undistort(image, out, CvMatrix(camera.K), camera.distortion);
  return out;
}

Eigen::Vector2d PixelToNormalized(const Camera& camera, const Eigen::Vector2d& pixel) {
  const double y = (pixel.y() - camera.cy()) / camera.fy();
  const double x = (pixel.x() - camera.cx() - camera.K(0, 1) * y) / camera.fx();
  return {x, y};
}

Eigen::Vector2d Project(const Camera& camera, const Eigen::Vector3d& point) {
  const Eigen::Vector3d p = camera.K * point;
  return p.head<2>() / p.z();
}

}  // namespace defrecon
