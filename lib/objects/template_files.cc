#include "objects/template_files.h"

#include "util/error.h"

namespace defrecon {

void WriteTemplateDescription(const TemplateDescription& t) {
  Json sources = Json::array();
  for (const SourceFile& s : t.record.sources)
    sources.push_back({{"path", s.path}, {"sha256", s.sha256}});
  Json j = {{"format_version", kTemplateFormatVersion},
            {"name", t.name},
            {"kind", ToString(t.kind)},
            {"object_json", t.object_json},
            {"material", t.record.material},
            {"notes", t.record.notes},
            {"manifest", t.record.manifest},
            {"sources", sources},
            {"features", t.features_file},
            {"texture", t.texture_file},
            {"extra", t.extra.is_null() ? Json::object() : t.extra}};
  WriteDeformation(t.record.deformation, j);
  if (!t.points_file.empty()) j["points"] = t.points_file;
  if (t.kind == ObjectKind::kDevelopable) {
    j["size_mm"] = {t.width_mm, t.height_mm};
    j["px_per_mm"] = t.px_per_mm;
  } else if (t.record.extent_mm) {
    j["extent_mm"] = *t.record.extent_mm;
  }
  WriteJsonFile(t.dir / "template.json", j);
}

TemplateDescription ReadTemplateDescription(const std::filesystem::path& dir) {
  const auto file = dir / "template.json";
  const std::string where = file.string();
  if (!std::filesystem::exists(file))
    Fail(where, "", "no such file (run sfm-template for this object first)");
  const Json j = ReadJsonFile(file);
  // Compared as the number it is: 1e10 does not convert to int.
  const Json& version = RequireField(j, "format_version", where);
  if (RequireNumber(version, where, "format_version") != kTemplateFormatVersion)
    Fail(where, "format_version",
         "expected " + std::to_string(kTemplateFormatVersion) + ", got " + version.dump() +
             " (rerun sfm-template)");
  TemplateDescription t;
  t.dir = dir;
  t.name = RequireObjectName(RequireField(j, "name", where), where, "name");
  t.kind = ParseObjectKind(RequireString(RequireField(j, "kind", where), where, "kind"), where);
  t.object_json = RequireString(RequireField(j, "object_json", where), where, "object_json");
  t.features_file =
      RequireRelativePathInside(RequireField(j, "features", where), where, "features");
  if (j.contains("texture") && j["texture"] != "")
    t.texture_file = RequireRelativePathInside(j["texture"], where, "texture");
  // Optional strings read as strings: value() threw nlohmann's type_error on anything else.
  if (j.contains("points")) t.points_file = RequireRelativePathInside(j["points"], where, "points");
  t.extra = j.value("extra", Json::object());
  ObjectRecord& r = t.record;
  r.name = t.name;
  r.kind = t.kind;
  r.material = RequireString(RequireField(j, "material", where), where, "material");
  r.deformation = ReadDeformation(j, where);
  if (j.contains("notes")) r.notes = RequireString(j["notes"], where, "notes");
  r.manifest = RequireString(RequireField(j, "manifest", where), where, "manifest");
  for (const Json& s : RequireField(j, "sources", where))
    r.sources.push_back({RequireString(RequireField(s, "path", where), where, "sources.path"),
                         RequireString(RequireField(s, "sha256", where), where, "sources.sha256")});
  if (t.kind == ObjectKind::kDevelopable) {
    const Json& size = RequireField(j, "size_mm", where);
    if (!size.is_array() || size.size() != 2) Fail(where, "size_mm", "expected [W, H]");
    t.width_mm = RequireNumber(size[0], where, "size_mm[0]");
    t.height_mm = RequireNumber(size[1], where, "size_mm[1]");
    t.px_per_mm = RequireNumber(RequireField(j, "px_per_mm", where), where, "px_per_mm");
    r.width_mm = t.width_mm;
    r.height_mm = t.height_mm;
  } else if (j.contains("extent_mm")) {
    r.extent_mm = RequireNumber(j["extent_mm"], where, "extent_mm");
  }
  return t;
}

}  // namespace defrecon
