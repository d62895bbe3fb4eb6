#include "sfm/object_template.h"

#include "util/error.h"
#include "util/files.h"
#include "util/sha256.h"
#include "util/version.h"

namespace defrecon {

namespace {

bool UpToDate(const std::filesystem::path& dir, const std::string& recipe) {
  try {
    const Json j = ReadJsonFile(dir / "template.json");
    return j.value("extra", Json::object()).value("recipe", std::string()) == recipe;
  } catch (const Error&) {
    return false;
  }
}

}  // namespace

void TemplateOptions::Check() const {
  sift.Check();
  sheet.Check();
  sfm.Check();
}

std::string TemplateRecipe(const ObjectRecord& record, const TemplateOptions& o) {
  std::string recipe = std::string("sfm-template ") + kVersion;
  for (const SourceFile& s : record.sources) recipe += " " + s.path + "=" + s.sha256;
  recipe += " px_per_mm=" + std::to_string(o.sheet.px_per_mm) +
            " max_features=" + std::to_string(o.sift.max_features) +
            " max_image_size=" + std::to_string(o.sift.max_image_size);
  if (record.kind == ObjectKind::kNonDevelopable)
    recipe += " min_registered_fraction=" + std::to_string(o.sfm.min_registered_fraction) +
              " min_points=" + std::to_string(o.sfm.min_points) +
              " extent_trim=" + std::to_string(o.sfm.extent_trim) +
              " extent_size_quantile=" + std::to_string(o.sfm.extent_size_quantile) +
              " colmap_threads=" + std::to_string(o.sfm.threads);
  return Sha256Hex(recipe);
}

std::string BuildObjectTemplate(const std::filesystem::path& folder,
                                const std::filesystem::path& work, const TemplateOptions& o,
                                bool force) {
  o.Check();
  const ObjectManifest m = ReadManifest(folder);
  const std::string folder_name = FolderName(folder);
  if (folder_name != m.name)
    Fail(m.file.string(), "name",
         "\"" + m.name + "\" differs from its folder's name \"" + folder_name +
             "\" (pipelines find objects by folder)");
  TemplateDescription t;
  t.name = m.name;
  t.kind = m.kind;
  t.object_json = std::filesystem::absolute(m.file).lexically_normal().string();
  t.record = MakeObjectRecord(m);
  const std::string recipe = TemplateRecipe(t.record, o);
  const std::filesystem::path out = work / m.name;
  RemoveDeadTemporaries(work);  // a killed run's, also when this one is up to date
  if (!force && UpToDate(out, recipe)) return "up to date";
  if (m.kind == ObjectKind::kNonDevelopable) {
    SfmOptions sfm = o.sfm;
    sfm.sift = o.sift;
    return BuildSfmTemplateFolder(m, sfm, recipe, out, t);
  }
  SheetOptions sheet = o.sheet;
  sheet.sift = o.sift;
  return BuildSheetTemplateFolder(m, sheet, recipe, out, t);
}

}  // namespace defrecon
