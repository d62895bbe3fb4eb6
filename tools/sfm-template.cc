// sfm-template: object folders -> WORK/<name>/ (template description, features, image).
#include <tbb/parallel_for.h>

#include "common/tool_main.h"
#include "sfm/object_template.h"
#include "util/error.h"
#include "util/progress.h"

using namespace defrecon;

int main(int argc, char** argv) {
  std::vector<std::string> objects;
  std::string work = "work";
  bool force = false;
  SiftCliOptions sift;
  TemplateOptions options;
  return RunTool(
      "sfm-template",
      "Builds the template of each object folder (OBJECTS/<name>/object.json) into "
      "WORK/<name>/: a developable object's photo is rectified to its flat sheet and its "
      "features extracted; a non-developable object's views go through COLMAP (matcher and "
      "mapper on the project's features) to 3D points with one averaged descriptor each, "
      "scaled by extent_mm. Objects whose inputs and options are unchanged are skipped.",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("objects", objects, "Object folders (each with an object.json)")
            ->required()
            ->check(CLI::ExistingDirectory);
        app.add_option("-w,--work", work, "Work folder receiving <name>/")->capture_default_str();
        app.add_option("--px-per-mm", options.sheet.px_per_mm,
                       "Resolution of the rectified sheet (0: the photo's own)")
            ->capture_default_str();
        app.add_option("--min-features", options.sheet.min_features,
                       "Fewer features than this on an object is an error")
            ->capture_default_str();
        app.add_flag("-f,--force", force, "Rebuild even when up to date");
        app.add_option("--colmap", options.sfm.colmap,
                       "COLMAP executable (non-developable objects)")
            ->capture_default_str();
        app.add_option("--colmap-threads", options.sfm.threads,
                       "COLMAP's threads per object: 1 gives the same template on every run; "
                       "0 all cores (faster for one object, not reproducible)")
            ->capture_default_str()
            ->check(CLI::Range(0, 1024));
        app.add_option("--min-registered", options.sfm.min_registered_fraction,
                       "Fraction of an object's views COLMAP must register (at least 3)")
            ->capture_default_str()
            ->check(CLI::Range(0.0, 1.0));
        app.add_option("--min-points", options.sfm.min_points,
                       "Fewer 3D points on a non-developable object is an error")
            ->capture_default_str();
        app.add_option("--extent-trim", options.sfm.extent_trim,
                       "Non-developable: extent_mm is matched by the points' range between this "
                       "quantile and its complement (over 1 - 2 trim), ignoring stray points")
            ->capture_default_str()
            ->check(CLI::Range(0.0, 0.25));
        app.add_option("--extent-size-quantile", options.sfm.extent_size_quantile,
                       "Non-developable: the extent is measured on the points no coarser than "
                       "this quantile of their features' size (coarse blobs on the object's "
                       "edge triangulate outside it)")
            ->capture_default_str()
            ->check(CLI::Range(0.5, 1.0));
        AddSiftOptions(app, sift);
      },
      [&]() {
        options.sift.max_features = sift.max_features;
        options.sift.max_image_size = sift.max_image_size;
        options.Check();
        Progress progress("sfm-template", objects.size());
        std::vector<std::string> errors(objects.size());
        tbb::parallel_for(size_t{0}, objects.size(), [&](size_t i) {
          try {
            Info("sfm-template: " + objects[i] + ": " +
                 BuildObjectTemplate(objects[i], work, options, force));
          } catch (const std::exception& e) {
            errors[i] = e.what();
          }
          progress.Step();
        });
        progress.Done();
        return ReportBatch("sfm-template", errors, "object(s)");
      });
}
