// Non-developable templates on the rendered cushion (sample_data/eval, 14 views with exact
// ground truth): sfm-template's wall time against COLMAP's own feature extraction, exhaustive
// matching and mapping of the same views in the same run (issue target: <= 1.2x), and the
// template's figures: views registered, reprojection error, surface RMSE against the true
// surface, LSCM angle and area distortion.
//   bench_sfm [OBJECT_FOLDER SCENE_JSON]   (defaults: sample_data/eval/objects/cushion and
//                                           sample_data/eval/scene.json)
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "meshing/flattening.h"
#include "objectdb/object_database.h"
#include "objects/manifest.h"
#include "objects/template_files.h"
#include "sfm/template_accuracy.h"
#include "synthesis/scene.h"
#include "util/error.h"

using namespace defrecon;
namespace fs = std::filesystem;

namespace {

double RunMs(const std::string& command) {
  const auto t0 = std::chrono::steady_clock::now();
  const int status = std::system(command.c_str());
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (status != 0) {
    std::fprintf(stderr, "bench_sfm: failed: %s\n", command.c_str());
    std::exit(1);
  }
  return ms;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const fs::path source = DEFRECON_SOURCE_DIR;
    const fs::path bin = DEFRECON_BIN_DIR;
    const fs::path object =
        argc > 1 ? fs::path(argv[1]) : source / "sample_data/eval/objects/cushion";
    const fs::path scene_file =
        argc > 2 ? fs::path(argv[2]) : source / "sample_data/eval/scene.json";
    const ObjectManifest m = ReadManifest(object);
    const fs::path tmp =
        fs::temp_directory_path() / ("defrecon-bench-sfm-" + std::to_string(getpid()));
    fs::remove_all(tmp);
    fs::create_directories(tmp / "colmap" / "sparse");
    const std::string q = "'";

    const double ours_ms = RunMs((bin / "sfm-template").string() + " -q -f -w " + q +
                                 (tmp / "work").string() + q + " " + q + object.string() + q);

    // COLMAP on its own: its SIFT (CPU), the same camera, the same matcher and mapper.
    const std::string db = q + (tmp / "colmap" / "database.db").string() + q;
    std::string camera = " --ImageReader.single_camera 1";
    if (m.camera) {
      std::string params;
      for (double p : m.camera->params) params += (params.empty() ? "" : ",") + std::to_string(p);
      camera += " --ImageReader.camera_model " + m.camera->model + " --ImageReader.camera_params " +
                params;
    }
    const std::string log = " > " + q + (tmp / "colmap" / "log.txt").string() + q + " 2>&1";
    const double extract_ms =
        RunMs("colmap feature_extractor --database_path " + db + " --image_path " + q +
              m.folder.string() + q + camera + " --SiftExtraction.use_gpu 0" + log);
    const double match_ms = RunMs("colmap exhaustive_matcher --database_path " + db +
                                  " --SiftMatching.use_gpu 0" + log);
    std::string mapper = "colmap mapper --database_path " + db + " --image_path " + q +
                         m.folder.string() + q + " --output_path " + q +
                         (tmp / "colmap" / "sparse").string() + q;
    if (m.camera) mapper += " --Mapper.ba_refine_focal_length 0 --Mapper.ba_refine_extra_params 0";
    const double map_ms = RunMs(mapper + log);
    const double colmap_ms = extract_ms + match_ms + map_ms;

    const double mesh_ms =
        RunMs((bin / "mesh-and-flatten").string() + " -q --db " + q +
              (tmp / "objects.db").string() + q + " " + q + (tmp / "work" / m.name).string() + q);
    const TemplateDescription t = ReadTemplateDescription(tmp / "work" / m.name);
    const ObjectDatabase database(tmp / "objects.db", ObjectDatabase::Mode::kReadOnly);
    const ObjectEntry e = database.LoadEntry(m.name);
    const SceneSpec scene = ReadSceneSpec(scene_file);
    const SceneObject* truth = scene.Find(m.name);
    if (!truth) Fail(scene_file.string(), "objects", "no object named " + m.name);
    const TemplateAccuracy a =
        MeasureTemplateAccuracy(e.mesh, SurfaceModel::Heightfield(truth->size_mm, truth->bumps));
    const FlatteningDistortion d = MeasureFlattening(e.mesh);

    std::printf("bench_sfm: %s, %zu views\n", m.name.c_str(), m.images.size());
    std::printf("  registered views          %d of %zu\n", t.extra.value("registered_views", 0),
                m.images.size());
    std::printf("  mean reprojection error   %.3f px\n",
                t.extra.value("mean_reprojection_error_px", 0.0));
    std::printf("  template points           %d\n", t.extra.value("num_points", 0));
    std::printf("  mesh                      %zu vertices, %zu faces, %zu features located\n",
                e.mesh.NumVertices(), e.mesh.NumFaces(), e.features.size());
    std::printf("  surface RMSE vs truth     %.3f mm = %.3f%% of extent %.1f mm (max %.2f mm)\n",
                a.rmse_mm, 100 * a.rmse_mm / m.extent_mm, m.extent_mm, a.max_mm);
    std::printf("  LSCM angle distortion     mean %.3f deg, max %.2f deg\n", d.mean_angle_deg,
                d.max_angle_deg);
    std::printf("  LSCM area distortion      mean |log(area P / area T)| %.4f, total ratio %.4f\n",
                d.mean_area, d.area_ratio);
    std::printf("  sfm-template              %.1f s (features %.1f, matching %.1f, mapping %.1f)\n",
                ours_ms / 1000, t.extra.value("features_ms", 0.0) / 1000,
                t.extra.value("matching_ms", 0.0) / 1000, t.extra.value("mapping_ms", 0.0) / 1000);
    std::printf(
        "  COLMAP alone              %.1f s (feature_extractor %.1f, exhaustive_matcher %.1f, "
        "mapper %.1f)\n",
        colmap_ms / 1000, extract_ms / 1000, match_ms / 1000, map_ms / 1000);
    std::printf("  ratio sfm-template/COLMAP %.2f (target <= 1.2)\n", ours_ms / colmap_ms);
    std::printf("  mesh-and-flatten          %.1f s\n", mesh_ms / 1000);
    fs::remove_all(tmp);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_sfm: error: %s\n", e.what());
    return 1;
  }
}
