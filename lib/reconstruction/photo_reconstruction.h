#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "model/object_model.h"
#include "objectdb/object_database.h"
#include "recognition/hypotheses_file.h"
#include "reconstruction/object_reconstruction.h"
#include "results/result_file.h"
#include "warp/warp_file.h"

namespace defrecon {

// The inputs of one photo folder OUT/<stem>/: hypotheses.json from recognize and a warp per
// hypothesis from detect-warp, read before any work so steps run out of order fail early
// (naming the missing file and the step to run).
struct PhotoInputs {
  std::filesystem::path dir;
  HypothesesFile hypotheses;
  std::vector<WarpResult> warps;  // one per hypothesis, in its order
};
PhotoInputs LoadPhotoInputs(const std::filesystem::path& dir);

// result.json is newer than hypotheses.json, every warp and the database `db`.
bool ResultUpToDate(const PhotoInputs& inputs, const std::filesystem::path& db);

struct PhotoReconstructionOptions {
  ReconstructionOptions reconstruction;
  // A photo without calibration (default camera) has its focal length estimated with the
  // shapes when the refinement runs; false keeps the default one.
  bool refine_focal = true;
  // And before that refinement, sampled over [0.4, 3] x the default at this many focal
  // lengths (SampleFocalScale in photo_reconstruction.cc); 0: the refinement starts from the
  // default.
  int focal_samples = 41;
  // Then the focal length's profile (the cost minimised over the shapes at each focal length)
  // walked downhill from the best sample in steps of 2%, each shape started from the last
  // one's, at most this many steps (FocalProfileMinimum); the refinement then continues from
  // its minimum's shapes. 0: the refinement starts afresh from the best sample.
  int focal_profile_steps = 12;
  // A photo without calibration whose sampled focal length is less certain than this
  // (FocalEstimate::spread_factor) has every object doubtful, whatever its own confidence:
  // the objects' depth follows the focal length's error, which the confidence model, fitted
  // on calibrated photos, does not see. 0: no such rule.
  double max_focal_spread = 1.06;
  bool load_textures = false;  // keep each object's texture (WritePhotoReconstruction's OBJs)
  // Every object with this model instead of its database record's (to compare models).
  std::optional<Deformation> deformation;
  void Check() const;
};

struct ReconstructedObject {
  ObjectRecord record;
  std::optional<ObjectTexture> texture;  // with load_textures, when the database has one
  ObjectReconstruction reconstruction;
};

struct PhotoReconstruction {
  std::filesystem::path image;
  ImageResult result;                        // result.json; result.camera is the one used
  std::vector<ReconstructedObject> objects;  // result.objects' reconstructions, in its order
};

// Every object detect-warp accepted in the photo, reconstructed (ReconstructObject,
// concurrently) with the photo's camera. A photo without calibration first lets each object
// refine the focal length with its shape, takes the inlier-weighted median of their
// estimates and reconstructs every object again with it fixed, so all meshes share one
// camera. Rejections (by detect-warp, by the reconstruction, objects no longer in `db`) go
// to result.rejected with their reason and figures.
PhotoReconstruction ReconstructPhoto(const PhotoInputs& inputs, const ObjectDatabase& db,
                                     const PhotoReconstructionOptions& options);

// OUT/<stem>/ through WriteResultFolder: result.json, <name>.ply per object, with `overlay`
// overlay.png on the photo and, with `obj`, <name>.obj (textured when loaded) per object.
// The photo is read first, so a photo that cannot be read leaves the previous result as it
// was. Without `overlay` the photo is not read again and no overlay.png is left.
void WritePhotoReconstruction(const std::filesystem::path& dir, const PhotoReconstruction& r,
                              bool obj, bool overlay = true);

}  // namespace defrecon
