#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "geometry/camera.h"
#include "geometry/mesh.h"
#include "util/json_io.h"

namespace defrecon {

// The per-image result OUT/<stem>/ (schemas/result.schema.json): result.json and
// one <name>.ply per accepted object (vertices in the camera frame, mm; u v the template
// parameterization). This is the one reader and writer of the format.

struct ResultObject {
  std::string name;
  std::string kind;  // developable | non-developable
  double score = 0;
  int matches = 0;
  int inliers = 0;
  std::string mesh;  // file name in the folder, "<name>.ply"
  double reprojection_rms_px = 0;
  Json extra = Json::object();  // further figures (analytic vs refined, ...), kept as written
};

struct RejectedHypothesis {
  std::string name;
  std::string reason;
  Json extra = Json::object();  // optional figures
};

// A photo without calibration: the focal length it was reconstructed with, in pixels, found
// by sampling (with its spread: within x/ spread_factor the cost stays within 10% of the
// best) and refined with the shapes.
struct FocalEstimate {
  double default_px = 0, sampled_px = 0, spread_factor = 1, refined_px = 0;
  // Where the walk down the focal length's profile from the sampled value ended, and its
  // steps; 0 / 0 when it was not walked.
  double profile_px = 0;
  int profile_steps = 0;
  // The profile minimum's 1-sigma uncertainty as a factor (the truth within x/ it about two
  // times in three), from the profile's curvature there against the reprojection noise; 0
  // when unknown (no profile, or no convex parabola).
  double sigma_factor = 0;
};

struct ImageResult {
  std::string image;  // the photo's path or file name
  Camera camera;
  std::optional<FocalEstimate> focal_estimate;
  std::vector<ResultObject> objects;
  std::vector<RejectedHypothesis> rejected;
  std::vector<std::pair<std::string, double>> timings_ms;  // per stage, in order

  const ResultObject* Find(const std::string& name) const;
};

constexpr const char* kResultFile = "result.json";

Json ResultToJson(const ImageResult& result);
// `where` names the file in errors.
ImageResult ResultFromJson(const Json& j, const std::string& where);

// Writes the result into OUT/<stem>/ beside the earlier steps' files: the meshes (keyed by
// object name, one per accepted object, written to its `mesh` file), `extra_files(dir)` for
// files such as overlay.png (write them atomically), and result.json last. A previous
// result is withdrawn first and its meshes no longer named are removed.
void WriteResultFolder(const std::filesystem::path& dir, const ImageResult& result,
                       const std::map<std::string, TriMesh>& meshes,
                       const std::function<void(const std::filesystem::path&)>& extra_files = {});

// Reads and validates result.json of a folder; every mesh it names must exist.
ImageResult ReadResultFolder(const std::filesystem::path& dir);

// The mesh of an accepted object of a result folder.
TriMesh ReadResultMesh(const std::filesystem::path& dir, const ResultObject& object);

}  // namespace defrecon
