#pragma once

#include <filesystem>
#include <string>

#include "features/sift_extractor.h"
#include "objects/sheet_template.h"
#include "sfm/sfm_template.h"

namespace defrecon {

// What sfm-template builds for an object folder, whichever its kind.
struct TemplateOptions {
  SiftOptions sift;    // both kinds: replaces sheet.sift and sfm.sift
  SheetOptions sheet;  // developable
  SfmOptions sfm;      // non-developable
  // Fails (defrecon::Error) naming the first option out of its range, its parts' included.
  void Check() const;
};

// Everything an object's template depends on (the version, the hashes of its sources, the
// options that change the output), hashed: template.json keeps it as extra.recipe.
std::string TemplateRecipe(const ObjectRecord& record, const TemplateOptions& options);

// Builds WORK/<name>/ of the object folder `folder` (OBJECTS/<name>/object.json, whose name
// must be the folder's): a developable object's photo rectified to its sheet
// (BuildSheetTemplateFolder), a non-developable object's views through COLMAP
// (BuildSfmTemplateFolder). An object whose template.json has the same recipe is skipped
// ("up to date") unless `force`. Returns a one-line summary.
std::string BuildObjectTemplate(const std::filesystem::path& folder,
                                const std::filesystem::path& work, const TemplateOptions& options,
                                bool force);

}  // namespace defrecon
