#include "recognition/photo_recognizer.h"

#include <algorithm>
#include <cctype>
#include <map>

#include "features/feature_file.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"

namespace defrecon {

bool HasImageExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* e :
       {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".ppm", ".pgm", ".pnm", ".webp"})
    if (ext == e) return true;
  return false;
}

std::vector<std::filesystem::path> CollectImages(const std::vector<std::string>& arguments) {
  std::vector<std::filesystem::path> images;
  for (const std::string& a : arguments) {
    const std::filesystem::path p(a);
    if (std::filesystem::is_directory(p)) {
      std::vector<std::filesystem::path> found;
      for (const auto& entry : std::filesystem::directory_iterator(p))
        if (entry.is_regular_file() && HasImageExtension(entry.path()) &&
            entry.path().filename().string()[0] != '.')
          found.push_back(entry.path());
      std::sort(found.begin(), found.end());
      images.insert(images.end(), found.begin(), found.end());
    } else if (std::filesystem::exists(p)) {
      // Files are taken as given: an unreadable one fails for itself, later.
      images.push_back(p);
    } else {
      Fail(a, "", "no such image file or folder");
    }
  }
  std::map<std::string, std::filesystem::path> by_stem;
  for (const auto& image : images) {
    const auto [it, inserted] = by_stem.emplace(ImageStem(image), image);
    if (!inserted && std::filesystem::absolute(it->second) != std::filesystem::absolute(image))
      Fail(image.string(), "",
           "shares its output folder '" + it->first + "' with " + it->second.string() +
               "; give images distinct stems");
  }
  images.erase(std::unique(images.begin(), images.end()), images.end());
  return images;
}

void RecognizeOptions::Check() const {
  sift.Check();
  rank.Check();
}

PhotoRecognition RecognizePhoto(const RecognitionIndex& index, const std::filesystem::path& image,
                                const RecognizeOptions& options) {
  options.Check();
  PhotoRecognition r;
  HypothesesFile& h = r.hypotheses;
  h.image = std::filesystem::absolute(image).lexically_normal();
  Stopwatch clock;
  const cv::Mat pixels = ReadImage(image, true);
  r.features = ExtractFeatures(pixels, options.sift);
  r.features.image_width = pixels.cols;
  r.features.image_height = pixels.rows;
  h.timings_ms["features"] = clock.Ms();
  h.image_width = pixels.cols;
  h.image_height = pixels.rows;
  h.camera = ResolveCamera(image, pixels.cols, pixels.rows, options.camera, &r.default_camera);
  if (r.default_camera)
    r.warnings.push_back(image.string() +
                         ": no camera.yml; default camera fx = fy = 1.2 max(w, h)");
  h.num_features = static_cast<int>(r.features.size());

  if (r.features.size() == 0)
    r.warnings.push_back(image.string() + ": no features found; no hypotheses");
  h.hypotheses = RecognizeDescriptors(index, r.features.descriptors, options.rank, &h.timings_ms);
  return r;
}

bool RecognitionUpToDate(const std::filesystem::path& out_dir, const std::filesystem::path& image,
                         const std::filesystem::path& camera_override,
                         const std::vector<std::filesystem::path>& inputs) {
  RemoveDeadTemporaries(out_dir.parent_path());  // up to date, nothing else would
  std::error_code ec;
  const auto t = std::filesystem::last_write_time(out_dir / "hypotheses.json", ec);
  if (ec) return false;
  std::vector<std::filesystem::path> files = CameraFiles(image, camera_override);
  files.push_back(image);
  files.insert(files.end(), inputs.begin(), inputs.end());
  for (const auto& f : files) {
    const auto ft = std::filesystem::last_write_time(f, ec);
    if (ec || ft > t) return false;
  }
  return true;
}

void WritePhotoRecognition(const std::filesystem::path& out_dir, const PhotoRecognition& result) {
  ReplaceDirectory(out_dir, [&](const std::filesystem::path& tmp) {
    WriteFeatureFile(tmp / result.hypotheses.features, result.features);
    WriteHypothesesFile(tmp / "hypotheses.json", result.hypotheses);
  });
}

}  // namespace defrecon
