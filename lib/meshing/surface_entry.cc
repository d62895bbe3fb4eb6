#include "meshing/surface_entry.h"

#include <cstdio>

#include "features/feature_file.h"
#include "geometry/mesh_io.h"
#include "objects/sheet_template.h"
#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {

ObjectEntry MakeSurfaceEntry(const ObjectRecord& record, const std::vector<Eigen::Vector3f>& points,
                             const Features& features, const SurfaceOptions& options,
                             double max_feature_distance, const std::string& where,
                             SurfaceEntryStats* stats_out) {
  if (points.size() != features.size())
    Fail(where, "features",
         std::to_string(features.size()) + " features for " + std::to_string(points.size()) +
             " points; expected one per point");
  SurfaceEntryStats stats;
  ObjectEntry e;
  e.record = record;
  e.mesh = ReconstructDiskSurface(points, options, where, &stats.surface);
  FlattenConformal(&e.mesh, where);
  e.face_metric = FaceMetrics(e.mesh);
  stats.flattening = MeasureFlattening(e.mesh);

  const std::vector<ClosestPoint> closest = ClosestPointsOnMesh(e.mesh, points);
  std::vector<int> kept;
  for (size_t i = 0; i < closest.size(); ++i) {
    const ClosestPoint& c = closest[i];
    if (c.distance > max_feature_distance * stats.surface.mean_edge) continue;
    const Eigen::Vector3i& f = e.mesh.faces[static_cast<size_t>(c.location.face)];
    const Eigen::Vector3f& w = c.location.barycentric;
    const Eigen::Vector2f uv =
        w[0] * e.mesh.uv[f[0]] + w[1] * e.mesh.uv[f[1]] + w[2] * e.mesh.uv[f[2]];
    Keypoint k = features.keypoints[i];
    k.x = uv.x();
    k.y = uv.y();
    e.features.keypoints.push_back(k);
    e.features.points.push_back(c.point);
    e.features.locations.push_back(c.location);
    kept.push_back(static_cast<int>(i));
  }
  e.features.descriptors = SelectFeatures(features, kept).descriptors;
  stats.features_in = features.size();
  stats.features_located = kept.size();
  if (stats_out) *stats_out = stats;
  return e;
}

ObjectEntry MakeSurfaceEntryFromTemplate(const TemplateDescription& t, const SurfaceOptions& o,
                                         std::string* summary) {
  const std::string where = (t.dir / "template.json").string();
  if (t.points_file.empty())
    Fail(where, "points", "missing: a non-developable template needs its points file");
  const std::vector<Eigen::Vector3f> points = ReadPly(t.dir / t.points_file).vertices;
  const Features features = ReadFeatureFile(t.dir / t.features_file);
  SurfaceEntryStats stats;
  ObjectEntry e =
      MakeSurfaceEntry(t.record, points, features, o, 2.0, t.name + " (" + where + ")", &stats);
  if (summary) {
    char line[320];
    std::snprintf(line, sizeof(line),
                  "%zu of %zu points used, %d holes filled, %.0f mm2; LSCM mean angle distortion "
                  "%.2f deg (max %.1f), mean |log area ratio| %.3f; %zu of %zu features located",
                  stats.surface.used_points, stats.surface.input_points, stats.surface.holes_filled,
                  stats.surface.area, stats.flattening.mean_angle_deg,
                  stats.flattening.max_angle_deg, stats.flattening.mean_area,
                  stats.features_located, stats.features_in);
    *summary = line;
  }
  return e;
}

void EntryOptions::Check() const {
  CheckAtLeast("EntryOptions", "target_vertices", target_vertices, 4);
  CheckAtLeast("EntryOptions", "spacing_mm", spacing_mm, 0);
  SurfaceOptions so = surface;
  so.target_vertices = target_vertices;
  so.Check();
}

ObjectEntry MakeEntryFromTemplate(const std::filesystem::path& dir, const EntryOptions& options,
                                  std::string* summary) {
  options.Check();
  const TemplateDescription t = ReadTemplateDescription(dir);
  if (t.kind == ObjectKind::kNonDevelopable) {
    SurfaceOptions so = options.surface;
    so.target_vertices = options.target_vertices;
    return MakeSurfaceEntryFromTemplate(t, so, summary);
  }
  if (summary) summary->clear();
  return MakeSheetEntryFromTemplate(t, options.spacing_mm, options.target_vertices);
}

}  // namespace defrecon
