// reconstruct: OUT/<stem>/ (hypotheses.json from recognize, warps/ from detect-warp) ->
// result.json, <name>.ply per accepted object, overlay.png (and textured OBJs on request).
#include <tbb/parallel_for.h>

#include <cmath>

#include "common/reconstruction_options.h"
#include "common/tool_main.h"
#include "objectdb/object_database.h"
#include "reconstruction/batch_summary.h"
#include "reconstruction/photo_reconstruction.h"
#include "util/error.h"
#include "util/progress.h"

using namespace defrecon;

namespace {

struct Options {
  std::vector<std::string> stems;
  std::string summarize;
  std::vector<std::string> summary_photos;
  std::string db;
  bool obj = false, force = false, overlay = true;
  std::string deformation;
  std::optional<double> stiffness;
  PhotoReconstructionOptions photo;
};

// Returns a one-line summary of the photo.
std::string ProcessPhoto(const fs::path& dir, const ObjectDatabase& db, const Options& o) {
  Stopwatch clock;
  const PhotoInputs in = LoadPhotoInputs(dir);
  if (!o.force && ResultUpToDate(in, o.db)) return "up to date";
  const PhotoReconstruction r = ReconstructPhoto(in, db, o.photo);
  WritePhotoReconstruction(dir, r, o.obj, o.overlay);
  return std::to_string(r.result.objects.size()) + " object(s), " +
         std::to_string(r.result.rejected.size()) + " rejected, " +
         std::to_string(std::lround(clock.Ms())) + " ms";
}

// --summarize: OUT/summary.json of the batch's result folders.
int Summarize(const Options& o) {
  const BatchSummary summary = SummarizeBatch(o.summarize, o.summary_photos);
  WriteBatchSummary(o.summarize, summary);
  for (const std::string& line : SummaryLines(summary)) Info("reconstruct: " + line);
  return summary.failed.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  return RunTool(
      "reconstruct",
      "Reconstructs in 3D every object detect-warp accepted in each photo folder OUT/<stem>/ "
      "with its deformation model, solved analytically and refined with Ceres. Writes "
      "result.json, <name>.ply (camera frame, mm; template u v; quality) and overlay.png.",
      argc, argv,
      [&](CLI::App& app) {
        // Not checked here: a missing folder fails that photo only.
        app.add_option("stems", o.stems, "Photo folders OUT/<stem>/ (after detect-warp)");
        app.add_option("--summarize", o.summarize,
                       "Only write OUT/summary.json of the result folders under OUT");
        app.add_option("--photo", o.summary_photos,
                       "With --summarize: the photo stems of the batch (default: every folder)");
        app.add_option("--db", o.db, "Object database")->check(CLI::ExistingFile);
        app.add_flag("--obj", o.obj, "Also write a textured <name>.obj per object");
        app.add_flag("!--no-overlay", o.overlay,
                     "Do not draw overlay.png: for large batches (its PNG encoding costs about "
                     "as much as reconstructing an object)");
        app.add_flag("!--fixed-focal", o.photo.refine_focal,
                     "Keep the default focal length of photos without calibration");
        app.add_option("--focal-samples", o.photo.focal_samples,
                       "Photos without calibration: focal lengths sampled over 0.4-3x the default "
                       "before the refinement (0: refine from the default)")
            ->capture_default_str();
        app.add_option(
               "--focal-profile-steps", o.photo.focal_profile_steps,
               "Photos without calibration: at most this many 2% steps walked down the "
               "focal length's profile from the best sample, each shape started from "
               "the last, the refinement continuing from its minimum (0: refine afresh from "
               "the best sample)")
            ->capture_default_str()
            ->check(CLI::Range(0, 100));
        app.add_option("--max-focal-spread", o.photo.max_focal_spread,
                       "Photos without calibration sampled less certainly (x/ factor) have "
                       "every object doubtful (0: never)")
            ->capture_default_str();
        app.add_flag("-f,--force", o.force, "Redo photos whose results are up to date");
        AddReconstructionOptions(app, o.photo.reconstruction);
        app.add_option("--deformation", o.deformation,
                       "Reconstruct every object with this model instead of its own (" +
                           DeformationKindNames() + ")");
        app.add_option("--stiffness", o.stiffness, "With --deformation extensible: its stiffness");
      },
      [&]() {
        if (!o.summarize.empty()) return Summarize(o);
        if (o.stems.empty() || o.db.empty())
          Fail("", "arguments", "expected --db FILE and photo folders OUT/<stem>/ (see --help)");
        o.photo.load_textures = o.obj;
        if (!o.deformation.empty())
          o.photo.deformation = {
              ParseDeformationKind(o.deformation, "reconstruct", "--deformation"), o.stiffness};
        o.photo.Check();  // once, not once per photo
        const ObjectDatabase db(o.db, ObjectDatabase::Mode::kReadOnly);
        Progress progress("reconstruct", o.stems.size());
        std::vector<std::string> errors(o.stems.size());
        tbb::parallel_for(size_t{0}, o.stems.size(), [&](size_t i) {
          try {
            Info("reconstruct: " + o.stems[i] + ": " + ProcessPhoto(o.stems[i], db, o));
          } catch (const std::exception& e) {
            errors[i] = e.what();
          }
          progress.Step();
        });
        progress.Done();
        return ReportBatch("reconstruct", errors, "photo(s)");
      });
}
