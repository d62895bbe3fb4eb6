#include "model/object_model.h"

#include <ctime>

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

std::string UtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

}  // namespace defrecon
