#pragma once

#include <nlohmann/json.hpp>

#include "util/files.h"

namespace defrecon {

using Json = nlohmann::json;

// JSON text, or a JSON file; invalid JSON (syntax, numbers beyond a double) fails naming
// `where` or the file, and the line and column of a syntax error.
Json ParseJson(const std::string& text, const std::string& where);
Json ReadJsonFile(const fs::path& path);

// Pretty-printed, written atomically.
void WriteJsonFile(const fs::path& path, const Json& value);

// Typed field access for validation: each names the file and the field in its error.
// `field` is a JSON pointer-like dotted path used in messages ("camera.params").
const Json& RequireField(const Json& object, const std::string& key, const std::string& where);
// Numbers must be finite and of magnitude up to 1e12 (nothing of ours is sane beyond).
double RequireNumber(const Json& value, const std::string& where, const std::string& field);
// An integer within [lo, hi], checked before any cast (a count of 1e12 does not fit an int).
int64_t RequireInteger(const Json& value, const std::string& where, const std::string& field,
                       int64_t lo, int64_t hi);
std::string RequireString(const Json& value, const std::string& where, const std::string& field);
// An object name: [a-z0-9_-]+ (names become folder, file and database keys).
bool IsObjectName(const std::string& name);
std::string RequireObjectName(const Json& value, const std::string& where,
                              const std::string& field);
// A path read from a file, relative to that file's folder and inside it: not absolute, no
// ".." component, not empty (a manifest's images, a template's files). Fails naming the field.
std::string RequireRelativePathInside(const Json& value, const std::string& where,
                                      const std::string& field);

}  // namespace defrecon
