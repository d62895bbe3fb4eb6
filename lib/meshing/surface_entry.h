#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "meshing/flattening.h"
#include "meshing/surface_meshing.h"
#include "model/object_model.h"
#include "objects/template_files.h"

namespace defrecon {

struct SurfaceEntryStats {
  SurfaceStats surface;
  FlatteningDistortion flattening;
  size_t features_in = 0, features_located = 0;
};

// The database entry of a non-developable object from its template points (millimetres) and
// their features (one per point, same order): T reconstructed and remeshed, P its LSCM
// flattening at equal area, G per face, each feature located at its closest point of T (those
// farther than `max_feature_distance` mean edges are dropped). Fails naming `where`.
ObjectEntry MakeSurfaceEntry(const ObjectRecord& record, const std::vector<Eigen::Vector3f>& points,
                             const Features& features, const SurfaceOptions& options,
                             double max_feature_distance, const std::string& where,
                             SurfaceEntryStats* stats);

// The same from a template folder written by sfm-template (points.ply + features.feat), with
// the figures of the result in one line for the log.
ObjectEntry MakeSurfaceEntryFromTemplate(const TemplateDescription& description,
                                         const SurfaceOptions& options, std::string* summary);

// What mesh-and-flatten makes of a template folder, whichever its kind.
struct EntryOptions {
  int target_vertices = 400;  // both kinds: replaces surface.target_vertices
  double spacing_mm = 0;      // developable: the grid's vertex spacing (0: from target_vertices)
  SurfaceOptions surface;     // non-developable
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// The database entry of the template folder `dir` written by sfm-template:
// MakeSheetEntryFromTemplate for a developable object, MakeSurfaceEntryFromTemplate (whose
// line of figures `summary` receives; empty for a sheet) for a non-developable one.
ObjectEntry MakeEntryFromTemplate(const std::filesystem::path& dir, const EntryOptions& options,
                                  std::string* summary);

}  // namespace defrecon
