#pragma once

#include <filesystem>
#include <string>

#include "model/object_model.h"
#include "util/json_io.h"

namespace defrecon {

// WORK/<name>/ as sfm-template writes it and mesh-and-flatten reads it:
//   template.json   this description (schemas/template.schema.json)
//   features.feat   features of the template image (feature_file.h)
//   rectified.jpg   developable: the sheet, fronto-parallel
//   points.ply      non-developable: the template points (mm), one per feature, same order;
//                   colmap/ beside it holds COLMAP's database, log and models
inline constexpr int kTemplateFormatVersion = 1;

struct TemplateDescription {
  std::filesystem::path dir;
  std::string name;
  ObjectKind kind = ObjectKind::kDevelopable;
  std::string object_json;  // absolute path of the manifest it came from
  ObjectRecord record;      // what goes into the database's objects row
  // developable
  double width_mm = 0, height_mm = 0, px_per_mm = 1;
  std::string features_file = "features.feat";
  std::string texture_file = "rectified.jpg";
  std::string points_file;  // non-developable: "points.ply"
  Json extra;               // stage-specific figures (homography, counts, timings)
};

void WriteTemplateDescription(const TemplateDescription& t);
// Fails naming the file and the field; `dir` is WORK/<name>.
TemplateDescription ReadTemplateDescription(const std::filesystem::path& dir);

}  // namespace defrecon
