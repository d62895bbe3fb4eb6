// sfm-template: object folders -> WORK/<name>/ (template description, features, image).
#include <tbb/parallel_for.h>

#include <mutex>

#include "common/tool_main.h"
#include "features/feature_file.h"
#include "objects/manifest.h"
#include "objects/sheet_template.h"
#include "objects/template_files.h"
#include "sfm/sfm_template.h"
#include "util/error.h"
#include "util/progress.h"
#include "util/sha256.h"
#include "util/version.h"

using namespace defrecon;

namespace {

struct Options {
  std::vector<std::string> objects;
  std::string work = "work";
  double px_per_mm = 0;
  int min_features = 50;
  bool force = false;
  SiftCliOptions sift;
  SfmOptions sfm;  // non-developable (its SIFT options come from `sift`)
};

// Everything the output depends on, so an unchanged object is skipped even when touched.
std::string RecipeHash(const ObjectRecord& record, const Options& o) {
  std::string recipe = std::string("sfm-template ") + kVersion;
  for (const SourceFile& s : record.sources) recipe += " " + s.path + "=" + s.sha256;
  recipe += " px_per_mm=" + std::to_string(o.px_per_mm) +
            " max_features=" + std::to_string(o.sift.max_features) +
            " max_image_size=" + std::to_string(o.sift.max_image_size);
  if (record.kind == ObjectKind::kNonDevelopable)
    recipe += " min_registered_fraction=" + std::to_string(o.sfm.min_registered_fraction) +
              " min_points=" + std::to_string(o.sfm.min_points) +
              " extent_trim=" + std::to_string(o.sfm.extent_trim);
  return Sha256Hex(recipe);
}

bool UpToDate(const fs::path& dir, const std::string& recipe) {
  try {
    const Json j = ReadJsonFile(dir / "template.json");
    return j.value("extra", Json::object()).value("recipe", std::string()) == recipe;
  } catch (const Error&) {
    return false;
  }
}

// Returns "built" or "up to date".
std::string ProcessObject(const fs::path& folder, const Options& o) {
  const ObjectManifest m = ReadManifest(folder);
  const std::string folder_name = FolderName(folder);
  if (folder_name != m.name)
    Fail(m.file.string(), "name",
         "\"" + m.name + "\" differs from its folder's name \"" + folder_name +
             "\" (pipelines find objects by folder)");
  const ObjectRecord record = MakeObjectRecord(m);
  const std::string recipe = RecipeHash(record, o);
  const fs::path out = fs::path(o.work) / m.name;
  if (!o.force && UpToDate(out, recipe)) return "up to date";
  if (m.kind == ObjectKind::kNonDevelopable) {
    SfmOptions so = o.sfm;
    so.sift.max_features = o.sift.max_features;
    so.sift.max_image_size = o.sift.max_image_size;
    TemplateDescription t;
    t.name = m.name;
    t.kind = m.kind;
    t.object_json = fs::absolute(m.file).lexically_normal().string();
    t.record = record;
    return BuildSfmTemplateFolder(m, so, recipe, out, t);
  }

  Stopwatch clock;
  const fs::path photo_path = m.ImagePath(0);
  const cv::Mat photo = ReadImage(photo_path, false);
  if (m.corners_px) {
    for (int i = 0; i < 4; ++i) {
      const auto& c = (*m.corners_px)[i];
      const double margin = 0.25 * std::max(photo.cols, photo.rows);
      if (c.x() < -margin || c.y() < -margin || c.x() > photo.cols + margin ||
          c.y() > photo.rows + margin)
        Fail(m.file.string(), "corners_px[" + std::to_string(i) + "]",
             "far outside the " + std::to_string(photo.cols) + "x" + std::to_string(photo.rows) +
                 " photo " + photo_path.string());
    }
  }
  SheetOptions so;
  so.px_per_mm = o.px_per_mm;
  so.min_features = o.min_features;
  so.sift.max_features = o.sift.max_features;
  so.sift.max_image_size = o.sift.max_image_size;
  const SheetTemplate sheet = BuildSheetTemplate(photo, m, so, photo_path.string());

  TemplateDescription t;
  t.name = m.name;
  t.kind = m.kind;
  t.object_json = fs::absolute(m.file).lexically_normal().string();
  t.record = record;
  t.width_mm = m.size_mm.x();
  t.height_mm = m.size_mm.y();
  t.px_per_mm = sheet.px_per_mm;
  Json h = Json::array();
  for (int r = 0; r < 3; ++r)
    h.push_back({sheet.photo_to_rectified(r, 0), sheet.photo_to_rectified(r, 1),
                 sheet.photo_to_rectified(r, 2)});
  t.extra = {{"recipe", recipe},
             {"photo", photo_path.string()},
             {"photo_size", {photo.cols, photo.rows}},
             {"photo_to_rectified", h},
             {"rectified_size", {sheet.rectified.cols, sheet.rectified.rows}},
             {"num_features", sheet.features.size()},
             {"time_ms", clock.Ms()}};
  ReplaceDirectory(out, [&](const fs::path& tmp) {
    t.dir = tmp;
    WriteFeatureFile(tmp / t.features_file, sheet.features);
    // JPEG: the texture is only looked at (and exported with the mesh), and PNG encoding
    // was a large part of ingesting one-photo sheets.
    WriteImage(tmp / t.texture_file, sheet.rectified, 95);
    WriteTemplateDescription(t);
  });
  return "built, " + std::to_string(sheet.features.size()) + " features, " +
         std::to_string(sheet.rectified.cols) + "x" + std::to_string(sheet.rectified.rows) +
         " px sheet";
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  return RunTool(
      "sfm-template",
      "Builds the template of each object folder (OBJECTS/<name>/object.json) into "
      "WORK/<name>/: a developable object's photo is rectified to its flat sheet and its "
      "features extracted; a non-developable object's views go through COLMAP (matcher and "
      "mapper on the project's features) to 3D points with one averaged descriptor each, "
      "scaled by extent_mm. Objects whose inputs and options are unchanged are skipped.",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("objects", o.objects, "Object folders (each with an object.json)")
            ->required()
            ->check(CLI::ExistingDirectory);
        app.add_option("-w,--work", o.work, "Work folder receiving <name>/")->capture_default_str();
        app.add_option("--px-per-mm", o.px_per_mm,
                       "Resolution of the rectified sheet (0: the photo's own)")
            ->capture_default_str();
        app.add_option("--min-features", o.min_features,
                       "Fewer features than this on an object is an error")
            ->capture_default_str();
        app.add_flag("-f,--force", o.force, "Rebuild even when up to date");
        app.add_option("--colmap", o.sfm.colmap, "COLMAP executable (non-developable objects)")
            ->capture_default_str();
        app.add_option("--min-registered", o.sfm.min_registered_fraction,
                       "Fraction of an object's views COLMAP must register (at least 3)")
            ->capture_default_str()
            ->check(CLI::Range(0.0, 1.0));
        app.add_option("--min-points", o.sfm.min_points,
                       "Fewer 3D points on a non-developable object is an error")
            ->capture_default_str();
        app.add_option("--extent-trim", o.sfm.extent_trim,
                       "Non-developable: extent_mm is matched by the points' range between this "
                       "quantile and its complement (over 1 - 2 trim), ignoring stray points")
            ->capture_default_str()
            ->check(CLI::Range(0.0, 0.25));
        AddSiftOptions(app, o.sift);
      },
      [&]() {
        Progress progress("sfm-template", o.objects.size());
        std::vector<std::string> errors(o.objects.size()), status(o.objects.size());
        tbb::parallel_for(size_t{0}, o.objects.size(), [&](size_t i) {
          try {
            status[i] = ProcessObject(o.objects[i], o);
            Info("sfm-template: " + o.objects[i] + ": " + status[i]);
          } catch (const std::exception& e) {
            errors[i] = e.what();
          }
          progress.Step();
        });
        progress.Done();
        return ReportBatch("sfm-template", errors, "object(s)");
      });
}
