// synth-scene: renders object folders (ingest layout) and query photos with exact ground
// truth from a scene specification (schemas/scene.schema.json).
#include <algorithm>

#include "common/tool_main.h"
#include "synthesis/scene.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"

using namespace defrecon;

int main(int argc, char** argv) {
  std::string spec_file, objects_dir, images_dir, gt_dir, truth_results;
  double truth_spacing = 5;
  std::vector<std::string> only;
  return RunTool(
      "synth-scene",
      "Renders, from a scene specification, the ingest folders OBJECTS/<name>/ of its database "
      "objects (a developable sheet's flat photo, a heightfield's ring of views) and its query "
      "photos IMAGES/<stem>.jpg with their cameras and ground truth GT/<stem>/ (true surfaces "
      "and poses, id mask, visible part of each template).",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("spec", spec_file, "Scene specification (JSON)")
            ->required()
            ->check(CLI::ExistingFile);
        app.add_option("--objects", objects_dir, "Write the database objects' folders here");
        CLI::Option* images =
            app.add_option("--images", images_dir, "Write the query photos and cameras here");
        CLI::Option* gt =
            app.add_option("--gt", gt_dir, "Write the photos' ground truth here (with --images)");
        app.add_option("--truth-results", truth_results,
                       "Also write the ground truth as results OUT/<stem>/ (evaluate's zero)")
            ->needs(images);
        app.add_option("--truth-spacing-mm", truth_spacing,
                       "Vertex spacing of the --truth-results meshes")
            ->capture_default_str()
            ->check(CLI::PositiveNumber);
        images->needs(gt);
        gt->needs(images);
        app.add_option("--only", only, "Render only these objects / photo stems")->delimiter(',');
        app.callback([&]() {
          if (objects_dir.empty() && images_dir.empty())
            throw CLI::ValidationError("nothing to do: give --objects and/or --images with --gt");
        });
      },
      [&]() {
        const SceneSpec spec = ReadSceneSpec(spec_file);
        auto wanted = [&](const std::string& name) {
          return only.empty() || std::find(only.begin(), only.end(), name) != only.end();
        };
        if (!objects_dir.empty()) {
          for (const SceneObject& o : spec.objects) {
            if (!o.in_database || !wanted(o.name)) continue;
            Stopwatch watch;
            WriteObjectFolder(spec, o, objects_dir);
            Info("synth-scene: object " + o.name + " (" + o.kind + ") in " +
                 std::to_string(static_cast<int>(watch.Ms())) + " ms");
          }
        }
        if (!images_dir.empty()) {
          WritePhotoCameras(spec, images_dir);
          Progress progress("synth-scene", spec.photos.size());
          for (size_t i = 0; i < spec.photos.size(); ++i) {
            if (wanted(spec.photos[i].stem)) {
              const GroundTruth truth = WritePhoto(spec, i, images_dir, gt_dir);
              if (!truth_results.empty())
                WriteTruthAsResult(truth, fs::path(truth_results) / spec.photos[i].stem,
                                   truth_spacing);
            }
            progress.Step(spec.photos[i].stem);
          }
          progress.Done();
        }
        return 0;
      });
}
