#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "geometry/mesh.h"
#include "model/object_model.h"
#include "util/json_io.h"

namespace defrecon {

// Writes `dir`/<name>.obj of `mesh` (uv = the object's parameterization P) and, with a
// texture, <name>_texture.<format> beside it. Texture coordinates span the sheet's size when
// the record has one, else the texture's own size in mm (its pixels over px_per_mm), else P.
void WriteTexturedObj(const std::filesystem::path& dir, const std::string& name,
                      const TriMesh& mesh, const ObjectRecord& record,
                      const std::optional<ObjectTexture>& texture);

// What 'objectdb list --json' prints of an object: its record, its feature count and its
// mesh's size.
Json ObjectJson(const ObjectRecord& record, size_t features, const TriMesh& mesh);
// What 'objectdb show' prints: ObjectJson, the manifest, the texture's figures and the metric.
Json ObjectEntryJson(const ObjectEntry& entry);
// The lines of 'objectdb list': the column titles, then one line an object.
std::string ObjectListHeader();
std::string ObjectListLine(const ObjectRecord& record, size_t features, size_t vertices);

}  // namespace defrecon
