#include "common/reconstruction_options.h"

namespace defrecon {

void AddReconstructionOptions(CLI::App& app, ReconstructionOptions& ro) {
  app.add_flag("!--no-refine", ro.refine, "Keep the analytical solution (no Ceres)");
  app.add_option("--isometry-weight", ro.refine_options.isometry_weight, "Isometry weight")
      ->capture_default_str();
  app.add_option("--uncalibrated-isometry-weight", ro.uncalibrated_isometry_weight,
                 "The same for photos without calibration (guessed intrinsics)")
      ->capture_default_str();
  app.add_option("--support-radius", ro.support_radius_mm,
                 "Template mm around a vertex in which --support-matches inliers make the "
                 "warp's depth there trusted (negative: the warp everywhere)")
      ->capture_default_str();
  app.add_option("--support-matches", ro.support_matches,
                 "Inliers a vertex needs within --support-radius")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option_function<std::string>(
         "--continuation",
         [&](const std::string& m) { ro.continuation.mode = ParseContinuation(m); },
         "Unmatched parts of sheets: bending (the matched part's bend carried on), template")
      ->default_str("bending");
  app.add_flag("!--no-rigid", ro.rigid_hypothesis, "Never start from the rigid pose");
  app.add_flag("!--no-rolled", ro.rolled_start,
               "Sheets: never start from the template rolled into the best-fitting cylinder");
  app.add_flag("!--no-roll-continuation", ro.roll_continuation,
               "Continue a sheet's unmatched part by --continuation even when the refinement "
               "from its fitted roll won (by default it follows that roll)");
  CLI::Option* photometric =
      app.add_flag("--photometric", ro.photometric.enabled,
                   "Also align the texture with the photo after the refinement for objects of "
                   "the other deformable models with at most --photometric-max-inliers inliers "
                   "(extensible objects always are; calibrated photos, objects with a texture)");
  app.add_flag_callback(
         "--no-photometric",
         [&ro] {
           ro.photometric.enabled = false;
           ro.photometric.extensible = false;
         },
         "Never align the texture with the photo, extensible objects included")
      ->excludes(photometric);
  app.add_flag("!--photometric-alone", ro.photometric.other_objects_occlude,
               "The texture alignment sees each object alone (by default the photo's other "
               "objects hide what they cover)");
  app.add_option("--photometric-max-inliers", ro.photometric.max_inliers,
                 "With --photometric: objects with more inliers skip it")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  app.add_option("--max-iterations", ro.refine_options.max_iterations,
                 "Solver iterations of the refinement, at most")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  app.add_option("--bending-weight", ro.refine_options.bending_weight,
                 "Weight of the Laplacian bending residuals")
      ->capture_default_str();
  app.add_option("--max-reprojection-px", ro.max_reprojection_rms_px,
                 "Reject a reconstruction whose reprojection RMS exceeds this")
      ->capture_default_str();
}

}  // namespace defrecon
