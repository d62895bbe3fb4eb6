#include "model/object_model.h"

#include <ctime>
#include <utility>

#include "util/error.h"

namespace defrecon {

std::string ToString(ObjectKind kind) {
  return kind == ObjectKind::kDevelopable ? "developable" : "non-developable";
}

ObjectKind ParseObjectKind(const std::string& text, const std::string& where) {
  if (text == "developable") return ObjectKind::kDevelopable;
  if (text == "non-developable") return ObjectKind::kNonDevelopable;
  Fail(where, "kind", "expected \"developable\" or \"non-developable\", got \"" + text + "\"");
}

namespace {
constexpr std::pair<DeformationKind, const char*> kDeformationNames[] = {
    {DeformationKind::kIsometric, "isometric"},
    {DeformationKind::kExtensible, "extensible"},
    {DeformationKind::kConformal, "conformal"},
    {DeformationKind::kRelief, "relief"},
    {DeformationKind::kRigid, "rigid"}};
}  // namespace

std::string ToString(DeformationKind kind) {
  for (const auto& [k, name] : kDeformationNames)
    if (k == kind) return name;
  return "?";
}

std::string DeformationKindNames() {
  std::string out;
  for (const auto& [k, name] : kDeformationNames)
    out += (out.empty() ? "" : ", ") + std::string(name);
  return out;
}

DeformationKind ParseDeformationKind(const std::string& text, const std::string& where,
                                     const std::string& field) {
  for (const auto& [k, name] : kDeformationNames)
    if (text == name) return k;
  Fail(where, field, "expected one of " + DeformationKindNames() + ", got \"" + text + "\"");
}

void Deformation::Check(const std::string& where) const {
  if (kind == DeformationKind::kExtensible) {
    if (!stiffness)
      Fail(where, "stiffness",
           "required for \"deformation\": \"extensible\" (pixels of reprojection error per unit "
           "of relative stretch, e.g. 20: a 5% stretch weighs 1 px)");
    if (!(*stiffness > 0 && *stiffness <= 1e6))
      Fail(where, "stiffness", "expected 0 < stiffness <= 1e6 (pixels per unit of stretch)");
  } else if (stiffness) {
    Fail(where, "stiffness",
         "only for \"deformation\": \"extensible\" (this object is " + ToString(kind) + ")");
  }
}

Deformation ReadDeformation(const Json& object, const std::string& where) {
  Deformation d;
  if (object.contains("deformation"))
    d.kind =
        ParseDeformationKind(RequireString(object["deformation"], where, "deformation"), where);
  if (object.contains("stiffness"))
    d.stiffness = RequireNumber(object["stiffness"], where, "stiffness");
  d.Check(where);
  return d;
}

void WriteDeformation(const Deformation& d, Json& object) {
  object["deformation"] = ToString(d.kind);
  if (d.stiffness) object["stiffness"] = *d.stiffness;
}

std::string UtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

}  // namespace defrecon
