#pragma once

#include <stdexcept>
#include <string>

namespace defrecon {

// The one exception type of the project. Its message is what the user reads, so it names the
// file, the field and what was expected: "objects/a/object.json: size_mm: expected [W, H]".
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Builds "where: field: what" with the empty parts left out.
std::string Describe(const std::string& where, const std::string& field, const std::string& what);

[[noreturn]] void Fail(const std::string& where, const std::string& field, const std::string& what);

}  // namespace defrecon
