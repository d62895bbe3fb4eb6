// synth-scene: renders object folders (ingest layout) and query photos with exact ground
// truth from a scene specification (schemas/scene.schema.json).
#include <algorithm>

#include "common/tool_main.h"
#include "synthesis/random_scene.h"
#include "synthesis/scene.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"

using namespace defrecon;

int main(int argc, char** argv) {
  std::string spec_file, objects_dir, images_dir, gt_dir, truth_results;
  double truth_spacing = 5;
  std::string random_spec;
  RandomSceneOptions random;
  std::vector<std::string> only;
  return RunTool(
      "synth-scene",
      "Renders, from a scene specification, the ingest folders OBJECTS/<name>/ of its database "
      "objects (a developable sheet's flat photo, a heightfield's ring of views) and its query "
      "photos IMAGES/<stem>.jpg with their cameras and ground truth GT/<stem>/ (true surfaces "
      "and poses, id mask, visible part of each template).",
      argc, argv,
      [&](CLI::App& app) {
        CLI::Option* spec = app.add_option("spec", spec_file, "Scene specification (JSON)")
                                ->check(CLI::ExistingFile);
        CLI::Option* random_opt = app.add_option(
            "--random-spec", random_spec,
            "Instead of reading a spec, draw one from --texture and --seed, write it here, "
            "and render from it");
        random_opt->excludes(spec);
        const auto drawn = [&](const char* name, auto& value, const std::string& help) {
          return app.add_option(name, value, help + " (--random-spec)")->capture_default_str();
        };
        drawn("--seed", random.seed, "Seed");
        drawn("--photos", random.photos, "Photos")->check(CLI::Range(0, 100000));
        app.add_option("--texture", random.textures, "Textures of --random-spec: one object each");
        drawn("--distractors", random.distractors, "The last N textures are not in the database");
        app.add_option("--background", random.backgrounds, "Background photos of --random-spec");
        drawn("--width", random.width, "Photo width");
        drawn("--height", random.height, "Photo height");
        drawn("--max-bend-deg", random.max_bend_deg, "Largest total bend of a sheet (degrees)");
        drawn("--min-span", random.min_span,
              "Smallest share of the photo's width an object's long side spans");
        drawn("--max-span", random.max_span, "Largest such share");
        drawn("--low-texture", random.low_texture_share,
              "Share of the objects with their contrast cut to 0.15-0.35");
        drawn("--non-developable", random.non_developable,
              "The last N database textures are cushions (heightfields), not sheets");
        drawn("--max-height-change", random.max_height_change,
              "Largest relative change of a cushion's bump heights in a photo");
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
            ->check(kAboveZero);
        images->needs(gt);
        gt->needs(images);
        app.add_option("--only", only, "Render only these objects / photo stems")->delimiter(',');
        app.callback([&]() {
          if (spec_file.empty() && random_spec.empty())
            throw CLI::ValidationError("give a scene specification or --random-spec");
          if (objects_dir.empty() && images_dir.empty() && random_spec.empty())
            throw CLI::ValidationError("nothing to do: give --objects and/or --images with --gt");
          if (!random_spec.empty() && random.textures.empty())
            throw CLI::ValidationError("--random-spec needs --texture files");
        });
      },
      [&]() {
        if (!random_spec.empty()) {
          // Absolute paths: the spec may live elsewhere than the working folder.
          for (auto* list : {&random.textures, &random.backgrounds})
            for (std::string& f : *list) f = fs::absolute(f).string();
          WriteJsonFile(random_spec, RandomSceneSpec(random));
          spec_file = random_spec;
        }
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
