// reconstruct: OUT/<stem>/ (hypotheses.json from recognize, warps/ from detect-warp) ->
// result.json, <name>.ply per accepted object, overlay.png (and textured OBJs on request).
#include <tbb/parallel_for.h>

#include <algorithm>
#include <map>

#include "common/tool_main.h"
#include "features/sift_extractor.h"
#include "geometry/mesh_io.h"
#include "objectdb/object_database.h"
#include "recognition/hypotheses_file.h"
#include "reconstruction/batch_summary.h"
#include "reconstruction/object_reconstruction.h"
#include "reconstruction/overlay.h"
#include "results/result_file.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"
#include "warp/warp_file.h"

using namespace defrecon;

namespace {

struct Options {
  std::vector<std::string> stems;
  std::string summarize;
  std::vector<std::string> summary_photos;
  std::string db;
  bool no_refine = false;
  bool no_rigid = false;
  bool obj = false;
  bool force = false;
  bool refine_focal = true;
  ReconstructionOptions reconstruction;
};

// The inputs of one photo, read before any work so steps run out of order fail early.
struct PhotoInputs {
  fs::path dir;
  HypothesesFile hypotheses;
  std::vector<WarpResult> warps;
};

PhotoInputs LoadInputs(const fs::path& dir) {
  PhotoInputs in;
  in.dir = dir;
  const fs::path hyp = dir / "hypotheses.json";
  if (!fs::exists(hyp)) Fail(hyp.string(), "", "missing; run recognize on the photo first");
  in.hypotheses = ReadHypothesesFile(hyp);
  for (const Hypothesis& h : in.hypotheses.hypotheses) {
    const fs::path warp = WarpPath(dir, h.name);
    if (!fs::exists(warp)) Fail(warp.string(), "", "missing; run detect-warp on the photo first");
    in.warps.push_back(ReadWarpFile(warp));
  }
  return in;
}

bool UpToDate(const PhotoInputs& in, const fs::path& db) {
  const fs::path result = in.dir / kResultFile;
  std::error_code ec;
  if (!fs::exists(result, ec)) return false;
  const auto t = fs::last_write_time(result);
  if (t < fs::last_write_time(in.dir / "hypotheses.json") || t < fs::last_write_time(db))
    return false;
  for (const WarpResult& w : in.warps)
    if (t < fs::last_write_time(WarpPath(in.dir, w.name))) return false;
  return true;
}

// Returns a one-line summary of the photo.
std::string ProcessPhoto(const fs::path& dir, const ObjectDatabase& db, const Options& o) {
  Stopwatch clock;
  const PhotoInputs in = LoadInputs(dir);
  if (!o.force && UpToDate(in, o.db)) return "up to date";
  const Camera& camera = in.hypotheses.camera;

  struct Job {
    const WarpResult* warp;
    ObjectRecord record;
    TriMesh templ;
    std::vector<Eigen::Vector3f> face_metric;
    ObjectFeatures features;
    std::optional<ObjectTexture> texture;
    ObjectReconstruction result;
  };
  std::vector<Job> jobs;
  ImageResult result;
  result.image = in.hypotheses.image.string();
  for (const WarpResult& w : in.warps) {
    if (w.status != WarpStatus::kAccepted) {
      result.rejected.push_back({w.name, "detect-warp: " + w.reason, Json::object()});
      continue;
    }
    Job job;
    job.warp = &w;
    const auto record = db.FindObject(w.name);
    if (!record) {
      result.rejected.push_back(
          {w.name, "object no longer in the database " + o.db, Json::object()});
      continue;
    }
    job.record = *record;
    job.templ = db.LoadMesh(record->id, &job.face_metric);
    job.features = db.LoadFeatures(record->id);
    if (o.obj) job.texture = db.LoadTexture(record->id);
    jobs.push_back(std::move(job));
  }
  // Objects of a photo are independent.
  const auto reconstruct_all = [&](const Camera& cam, const ReconstructionOptions& options) {
    tbb::parallel_for(size_t{0}, jobs.size(), [&](size_t i) {
      Job& j = jobs[i];
      j.result = ReconstructObject(j.templ, j.face_metric, j.features, *j.warp, cam, options);
    });
  };
  Camera used = camera;
  std::string focal_note;
  const ReconstructionOptions& options = o.reconstruction;
  if (camera.IsDefault() && options.refine && o.refine_focal) {
    // Uncalibrated photo: each object estimates the focal length with its shape; the photo
    // takes the inlier-weighted median, and every object is refined again with it fixed, so
    // all meshes share one camera.
    ReconstructionOptions free_focal = options;
    free_focal.refine_options.refine_focal = true;
    reconstruct_all(camera, free_focal);
    std::vector<std::pair<double, int>> estimates;
    for (const Job& j : jobs)
      if (j.result.accepted)
        estimates.emplace_back(j.result.refine.focal_scale,
                               static_cast<int>(j.warp->inliers.size()));
    if (!estimates.empty()) {
      std::sort(estimates.begin(), estimates.end());
      int total = 0, seen = 0;
      for (const auto& e : estimates) total += e.second;
      double scale = estimates.back().first;
      for (const auto& e : estimates) {
        seen += e.second;
        if (2 * seen >= total) {
          scale = e.first;
          break;
        }
      }
      used.K.topRows<2>().leftCols<2>() *= scale;
      char note[120];
      std::snprintf(note, sizeof(note), "default, focal length refined to %.1f px", used.fx());
      focal_note = note;
    }
  }
  reconstruct_all(used, options);
  if (!focal_note.empty()) used.source = focal_note;
  result.camera = used;

  std::map<std::string, TriMesh> meshes;
  std::vector<OverlayMesh> overlay;
  double analytic_ms = 0, refine_ms = 0;
  for (const Job& j : jobs) {
    analytic_ms += j.result.analytic_ms;
    refine_ms += j.result.refine_ms;
    const ObjectReconstruction& r = j.result;
    Json figures = {{"analytic_reprojection_rms_px", r.analytic_reprojection_rms_px},
                    {"valid_vertices", r.valid_vertices},
                    {"supported_vertices", r.supported_vertices},
                    {"rigid_reprojection_rms_px", r.rigid_reprojection_rms_px},
                    {"initial_shape", r.initial_shape},
                    {"vertices", j.templ.NumVertices()},
                    {"refined", !o.no_refine},
                    {"refine_iterations", r.refine.iterations},
                    {"isometry_rms", r.refine.isometry_rms},
                    {"analytic_ms", r.analytic_ms},
                    {"refine_ms", r.refine_ms}};
    if (!r.accepted) {
      result.rejected.push_back({j.warp->name, r.reason, figures});
      continue;
    }
    ResultObject obj;
    obj.name = j.warp->name;
    obj.kind = ToString(j.record.kind);
    obj.score = j.warp->score;
    obj.matches = j.warp->num_putative;
    obj.inliers = static_cast<int>(j.warp->inliers.size());
    obj.mesh = j.warp->name + ".ply";
    obj.reprojection_rms_px = r.refine.reprojection_rms_px;
    obj.extra = figures;
    result.objects.push_back(obj);
    meshes[obj.name] = r.mesh;
    overlay.push_back({obj.name, r.mesh});
  }
  double recognize_ms = 0, warp_ms = 0;
  for (const auto& [stage, ms] : in.hypotheses.timings_ms) recognize_ms += ms;
  for (const WarpResult& w : in.warps)
    if (const auto total = w.timings_ms.find("total"); total != w.timings_ms.end())
      warp_ms += total->second;  // the sum of its stages (and what lies between them)
  result.timings_ms = {{"recognize", recognize_ms},
                       {"detect_warp", warp_ms},
                       {"reconstruct_analytic", analytic_ms},
                       {"reconstruct_refine", refine_ms}};

  const cv::Mat photo = ReadImage(in.hypotheses.image, false);
  WriteResultFolder(dir, result, meshes, [&](const fs::path& out) {
    const cv::Mat picture = DrawOverlay(photo, used, overlay);
    WriteImage(out / "overlay.png", picture);
    if (!o.obj) return;
    for (const Job& j : jobs) {
      if (!j.result.accepted) continue;
      std::string texture_file;
      double uw = j.record.width_mm.value_or(1), vh = j.record.height_mm.value_or(1);
      if (j.texture) {
        texture_file = j.warp->name + "_texture." + j.texture->format;
        WriteFileAtomic(out / texture_file,
                        std::string(j.texture->data.begin(), j.texture->data.end()));
        if (!j.record.width_mm) {
          uw = j.texture->width / j.texture->px_per_mm;
          vh = j.texture->height / j.texture->px_per_mm;
        }
      }
      WriteObj(out / (j.warp->name + ".obj"), j.result.mesh, uw, vh, texture_file);
    }
  });
  char line[200];
  std::snprintf(line, sizeof(line), "%zu object(s), %zu rejected, %.0f ms", result.objects.size(),
                result.rejected.size(), clock.Ms());
  return line;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  return RunTool(
      "reconstruct",
      "Reconstructs in 3D every object detect-warp accepted in each photo folder OUT/<stem>/: "
      "analytical isometric shape-from-template refined with Ceres. Writes result.json, "
      "<name>.ply (x y z in the camera frame, mm; u v template coordinates) and overlay.png.",
      argc, argv,
      [&](CLI::App& app) {
        // Not checked here: a missing folder fails that photo only.
        app.add_option("stems", o.stems, "Photo folders OUT/<stem>/ (after detect-warp)");
        app.add_option("--summarize", o.summarize,
                       "Only write OUT/summary.json of the result folders under OUT");
        app.add_option("--photo", o.summary_photos,
                       "With --summarize: the photo stems of the batch (default: every folder)");
        app.add_option("--db", o.db, "Object database")->check(CLI::ExistingFile);
        app.add_flag("--no-refine", o.no_refine, "Keep the analytical solution (no Ceres)");
        app.add_flag("--obj", o.obj, "Also write a textured <name>.obj per object");
        app.add_flag("!--fixed-focal", o.refine_focal,
                     "Keep the default focal length of photos without calibration (by default it "
                     "is refined with the shapes)");
        app.add_flag("-f,--force", o.force, "Redo photos whose results are up to date");
        app.add_option("--isometry-weight", o.reconstruction.refine_options.isometry_weight,
                       "Weight of the edge-length isometry residuals")
            ->capture_default_str();
        app.add_option("--uncalibrated-isometry-weight",
                       o.reconstruction.uncalibrated_isometry_weight,
                       "The same for photos without calibration (default camera), whose guessed "
                       "intrinsics cannot be exactly isometric")
            ->capture_default_str();
        app.add_option("--support-radius", o.reconstruction.support_radius_mm,
                       "Template mm around a vertex in which --support-matches inliers make the "
                       "warp's depth there trusted; elsewhere the template is fitted to the "
                       "supported neighbours (negative: the warp everywhere)")
            ->capture_default_str();
        app.add_flag("--no-rigid", o.no_rigid,
                     "Never start from the template posed rigidly, always from the analytical "
                     "shape");
        app.add_option("--support-matches", o.reconstruction.support_matches,
                       "Inliers a vertex needs within --support-radius")
            ->capture_default_str()
            ->check(CLI::Range(1, 1000));
        app.add_option("--max-iterations", o.reconstruction.refine_options.max_iterations,
                       "Solver iterations of the refinement, at most")
            ->check(CLI::Range(1, 10000))
            ->capture_default_str();
        app.add_option("--bending-weight", o.reconstruction.refine_options.bending_weight,
                       "Weight of the Laplacian bending residuals")
            ->capture_default_str();
        app.add_option("--max-reprojection-px", o.reconstruction.max_reprojection_rms_px,
                       "Reject a reconstruction whose reprojection RMS exceeds this")
            ->capture_default_str();
      },
      [&]() {
        if (!o.summarize.empty()) {
          const Json summary = SummarizeBatch(o.summarize, o.summary_photos);
          WriteJsonFile(fs::path(o.summarize) / "summary.json", summary);
          for (const Json& photo : summary["per_photo"]) {
            std::string names;
            for (const Json& n : photo["objects"]) names += " " + n.get<std::string>();
            Info("reconstruct: " + photo["photo"].get<std::string>() + ":" +
                 (names.empty() ? " no object" : names));
          }
          Info("reconstruct: " + (fs::path(o.summarize) / "summary.json").string() + ": " +
               std::to_string(summary["photos"].get<int>()) + " photo(s), " +
               std::to_string(summary["objects_accepted"].get<int>()) + " object(s), " +
               std::to_string(summary["failed"].size()) + " failed");
          return summary["failed"].empty() ? 0 : 1;
        }
        if (o.stems.empty() || o.db.empty())
          Fail("", "arguments", "expected --db FILE and photo folders OUT/<stem>/ (see --help)");
        o.reconstruction.refine = !o.no_refine;
        o.reconstruction.rigid_hypothesis = !o.no_rigid;
        const ObjectDatabase db(o.db, ObjectDatabase::Mode::kReadOnly);
        Progress progress("reconstruct", o.stems.size());
        std::vector<std::string> errors(o.stems.size());
        tbb::parallel_for(size_t{0}, o.stems.size(), [&](size_t i) {
          try {
            const std::string summary = ProcessPhoto(o.stems[i], db, o);
            Info("reconstruct: " + o.stems[i] + ": " + summary);
          } catch (const std::exception& e) {
            errors[i] = e.what();
          }
          progress.Step();
        });
        progress.Done();
        return ReportBatch("reconstruct", errors, "photo(s)");
      });
}
