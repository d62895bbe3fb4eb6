#include "util/error.h"

namespace defrecon {

std::string Describe(const std::string& where, const std::string& field, const std::string& what) {
  std::string out;
  for (const std::string* part : {&where, &field, &what}) {
    if (part->empty()) continue;
    if (!out.empty()) out += ": ";
    out += *part;
  }
  return out;
}

void Fail(const std::string& where, const std::string& field, const std::string& what) {
  throw Error(Describe(where, field, what));
}

}  // namespace defrecon
