#include "report/batch_report.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <map>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <utility>

#include "imageio/image_io.h"
#include "objectdb/object_database.h"
#include "report/mesh_script.h"
#include "report/report_pages.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"

namespace defrecon {

namespace {

// Inside every report: what tells a report folder, which may be replaced, from any other.
constexpr const char* kMarker = ".defrecon-report";
// The photo's overlay as written by reconstruct (lib/reconstruction/photo_reconstruction.h).
constexpr const char* kOverlayFile = "overlay.png";

using EvaluationErrors = std::map<std::pair<std::string, std::string>, EvaluatedError>;

// The image scaled down to fit max_width x max_height (never up), as JPEG bytes.
std::string Jpeg(const cv::Mat& image, int max_width, int max_height, int quality) {
  const double scale = std::min({1.0, static_cast<double>(max_width) / image.cols,
                                 static_cast<double>(max_height) / image.rows});
  cv::Mat scaled = image;
  if (scale < 1) cv::resize(image, scaled, cv::Size(), scale, scale, cv::INTER_AREA);
  const std::vector<unsigned char> bytes = EncodeImage(scaled, ImageFormat::kJpeg, quality);
  return std::string(bytes.begin(), bytes.end());
}

void CheckReportFolder(const fs::path& dir) {
  if (!fs::exists(dir)) return;
  if (!fs::is_directory(dir))
    Fail(dir.string(), "", "exists and is not a folder; choose another with -o");
  if (fs::exists(dir / kResultFile))
    Fail(dir.string(), "",
         "is a photo's result folder (it holds result.json); write the report elsewhere with -o");
  if (!fs::is_empty(dir) && !fs::exists(dir / kMarker))
    Fail(dir.string(), "",
         std::string("exists and is not a report (no ") + kMarker +
             " in it); remove it or choose another folder with -o");
}

uintmax_t FolderBytes(const fs::path& dir) {
  uintmax_t bytes = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    if (entry.is_regular_file()) bytes += entry.file_size();
  return bytes;
}

// A stem of the summary becomes a file name of the report: one plain path component.
void CheckStem(const std::string& stem, const fs::path& summary_file) {
  if (stem.empty() || stem == "." || stem == ".." || stem.find('/') != std::string::npos)
    Fail(summary_file.string(), "per_photo", "expected photo stems, got \"" + stem + "\"");
}

ReportObject LoadObject(const fs::path& folder, const std::string& stem, const ResultObject& r,
                        const EvaluationErrors& errors, const fs::path& tmp, ReportStats* stats) {
  ReportObject o;
  o.result = r;
  const TriMesh mesh = ReadResultMesh(folder, r);
  o.ply = folder / r.mesh;
  stats->shown_bytes += fs::file_size(o.ply);
  o.has_quality = !mesh.quality.empty();
  o.vertices = mesh.NumVertices();
  o.faces = mesh.NumFaces();
  o.mesh_script = fs::path("photos") / stem / (r.name + ".mesh.js");
  WriteFileAtomic(tmp / o.mesh_script, MeshScript(r.name, mesh));
  if (const auto it = r.extra.find("confidence"); it != r.extra.end() && it->is_number())
    o.confidence = it->get<double>();
  if (const auto it = r.extra.find("verdict"); it != r.extra.end() && it->is_string())
    o.verdict = it->get<std::string>();
  if (const auto it = errors.find({stem, r.name}); it != errors.end()) o.error = it->second;
  ++stats->objects;
  return o;
}

ReportPhoto LoadPhoto(const fs::path& out, const std::string& stem, const EvaluationErrors& errors,
                      const fs::path& tmp, ReportStats* stats) {
  ReportPhoto p;
  const fs::path folder = out / stem;
  p.stem = stem;
  p.result = ReadResultFolder(folder);
  p.result_file = folder / kResultFile;
  const fs::path overlay = folder / kOverlayFile;
  if (fs::exists(overlay)) {
    const cv::Mat image = ReadImage(overlay, false);
    p.overlay = fs::path("photos") / stem / "overlay.jpg";
    p.thumbnail = fs::path("photos") / stem / "thumbnail.jpg";
    WriteFileAtomic(tmp / p.overlay, Jpeg(image, 1600, 1600, 82));
    WriteFileAtomic(tmp / p.thumbnail, Jpeg(image, 240, 160, 75));
    p.overlay_original = overlay;
    stats->shown_bytes += fs::file_size(overlay);
  }
  for (const ResultObject& r : p.result.objects)
    p.objects.push_back(LoadObject(folder, stem, r, errors, tmp, stats));
  return p;
}

std::vector<ReportDatabaseObject> LoadDatabaseObjects(const fs::path& path,
                                                      const BatchSummary& summary,
                                                      const fs::path& tmp) {
  if (!fs::is_regular_file(path))
    Fail(path.string(), "", "no such file (expected the object database of the batch)");
  const ObjectDatabase db(path, ObjectDatabase::Mode::kReadOnly);
  std::vector<ReportDatabaseObject> objects;
  for (const ObjectRecord& r : db.ListObjects()) {
    ReportDatabaseObject d;
    d.record = r;
    if (const auto it = summary.objects.find(r.name); it != summary.objects.end())
      d.detections = it->second;
    if (const std::optional<ObjectTexture> t = db.LoadTexture(r.id)) {
      const cv::Mat image = DecodeImage(t->data.data(), t->data.size(), false,
                                        path.string() + ": texture of " + r.name);
      d.texture = fs::path("objects") / (r.name + ".jpg");
      WriteFileAtomic(tmp / d.texture, Jpeg(image, 160, 120, 75));
    }
    objects.push_back(std::move(d));
  }
  return objects;
}

}  // namespace

fs::path FindReportAssets() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) Fail("/proc/self/exe", "", "cannot tell where this tool is (give --assets)");
  const fs::path assets =
      (exe.parent_path() / ".." / "share" / "defrecon" / "report").lexically_normal();
  CheckReportAssets(assets);
  return assets;
}

void CheckReportAssets(const fs::path& assets) {
  for (const char* file : kReportAssetFiles)
    if (!fs::is_regular_file(assets / file))
      Fail((assets / file).string(), "",
           "missing: expected the report's web assets (three.js from npm, put there by the "
           "build's target report_web, or installed under <prefix>/share/defrecon/report)");
}

ReportStats WriteBatchReport(const ReportInputs& inputs, const fs::path& dir) {
  CheckReportAssets(inputs.assets);
  ReportContent c;
  c.summary = ReadBatchSummary(inputs.out);
  const fs::path summary_file = inputs.out / kSummaryFile;
  for (const BatchSummary::Photo& p : c.summary.per_photo) CheckStem(p.photo, summary_file);
  EvaluationErrors errors;
  if (!inputs.evaluation.empty()) {
    errors = ReadEvaluationErrors(inputs.evaluation);
    c.evaluated = true;
    c.evaluation_name = inputs.evaluation.filename().string();
  }
  CheckReportFolder(dir);
  c.report_dir = fs::absolute(dir).lexically_normal();
  c.out = fs::absolute(inputs.out).lexically_normal();
  c.with_database = !inputs.database.empty();
  c.database_name = inputs.database.filename().string();

  ReportStats stats;
  stats.photos = c.summary.per_photo.size();
  stats.failed = c.summary.failed.size();
  Progress progress("report", stats.photos);
  ReplaceDirectory(dir, [&](const fs::path& tmp) {
    // The photos in parallel (decoding and encoding images is most of the work), each into
    // its own slot and folder.
    const std::vector<BatchSummary::Photo>& photos = c.summary.per_photo;
    c.photos.resize(photos.size());
    std::vector<ReportStats> photo_stats(photos.size());
    tbb::parallel_for(size_t{0}, photos.size(), [&](size_t i) {
      c.photos[i] = LoadPhoto(inputs.out, photos[i].photo, errors, tmp, &photo_stats[i]);
      progress.Step(photos[i].photo);
    });
    for (const ReportStats& s : photo_stats) {
      stats.objects += s.objects;
      stats.shown_bytes += s.shown_bytes;
    }
    if (c.with_database) {
      c.database_objects = LoadDatabaseObjects(inputs.database, c.summary, tmp);
      stats.database_objects = c.database_objects.size();
      WriteFileAtomic(tmp / kObjectsPage, ObjectsPage(c));
    }
    for (size_t i = 0; i < c.photos.size(); ++i)
      WriteFileAtomic(tmp / PhotoPagePath(c.photos[i].stem), PhotoPage(c, i));
    fs::create_directories(tmp / "assets");
    for (const char* file : kReportAssetFiles)
      fs::copy_file(inputs.assets / file, tmp / "assets" / file);
    WriteFileAtomic(tmp / kMarker, "A defrecon batch report of " + c.out.string() +
                                       "; 'report' replaces this folder as a whole.\n");
    // Last: a report without index.html is visibly incomplete, even copied half-way.
    WriteFileAtomic(tmp / kIndexPage, IndexPage(c));
    stats.bytes = FolderBytes(tmp);
  });
  progress.Done();
  return stats;
}

}  // namespace defrecon
