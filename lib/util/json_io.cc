#include "util/json_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "util/error.h"

namespace defrecon {

// Deeper than any file of ours (5 levels), and shallow enough for nlohmann::json's recursive
// copies and dumps, which a file of 100 000 '[' made overflow the stack.
constexpr int kMaxJsonDepth = 100;

Json ParseJson(const std::string& text, const std::string& where) {
  try {
    return Json::parse(text, [&](int depth, Json::parse_event_t, Json&) {
      if (depth > kMaxJsonDepth)
        Fail(where, "",
             "invalid JSON: nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      return true;
    });
  } catch (const Json::out_of_range& e) {
    // A number too large for a double (1e999).
    Fail(where, "", std::string("invalid JSON: ") + e.what());
  } catch (const Json::parse_error& e) {
    // Turn the byte offset into a line and column people can jump to.
    size_t line = 1, col = 1;
    for (size_t i = 0; i < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    Fail(where, "line " + std::to_string(line) + ", column " + std::to_string(col), "invalid JSON");
  }
}

Json ReadJsonFile(const fs::path& path) { return ParseJson(ReadFile(path), path.string()); }

void WriteJsonFile(const fs::path& path, const Json& value) {
  WriteFileAtomic(path, value.dump(2) + "\n");
}

const Json& RequireField(const Json& object, const std::string& key, const std::string& where) {
  auto it = object.find(key);
  if (it == object.end()) Fail(where, key, "missing required field");
  return *it;
}

double RequireNumber(const Json& value, const std::string& where, const std::string& field) {
  if (!value.is_number()) Fail(where, field, "expected a number, got " + value.dump());
  const double v = value.get<double>();
  // No field of ours is sane beyond this (pixels, millimetres, milliseconds, scores); bigger
  // ones only turn into infinities and nulls further on.
  if (!std::isfinite(v) || std::abs(v) > 1e12)
    Fail(where, field, "is " + value.dump() + ", expected a finite number of magnitude up to 1e12");
  return v;
}

int64_t RequireInteger(const Json& value, const std::string& where, const std::string& field,
                       int64_t lo, int64_t hi) {
  const std::string expected =
      "expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got ";
  if (!value.is_number()) Fail(where, field, expected + value.dump());
  const double v = value.get<double>();
  if (!(v >= static_cast<double>(lo) && v <= static_cast<double>(hi)) || v != std::floor(v))
    Fail(where, field, expected + value.dump());
  // Integers beyond 2^53 lose digits as doubles: compare them as the integers they are.
  if (value.is_number_integer()) {
    const bool negative = value.is_number_unsigned() ? false : value.get<int64_t>() < 0;
    if (!negative && value.get<uint64_t>() > static_cast<uint64_t>(hi))
      Fail(where, field, expected + value.dump());
    if (negative && value.get<int64_t>() < lo) Fail(where, field, expected + value.dump());
    return negative ? value.get<int64_t>() : static_cast<int64_t>(value.get<uint64_t>());
  }
  return static_cast<int64_t>(v);
}

std::string RequireString(const Json& value, const std::string& where, const std::string& field) {
  if (!value.is_string()) Fail(where, field, "expected a string, got " + value.dump());
  return value.get<std::string>();
}

bool IsObjectName(const std::string& name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

std::string RequireObjectName(const Json& value, const std::string& where,
                              const std::string& field) {
  const std::string name = RequireString(value, where, field);
  if (!IsObjectName(name)) Fail(where, field, "expected [a-z0-9_-]+, got \"" + name + "\"");
  return name;
}

std::string RequireRelativePathInside(const Json& value, const std::string& where,
                                      const std::string& field) {
  const std::string text = RequireString(value, where, field);
  const std::filesystem::path p(text);
  bool inside = !text.empty() && p.is_relative() && text.find('\0') == std::string::npos;
  for (const auto& part : p)
    if (part == "..") inside = false;
  if (!inside)
    Fail(where, field,
         "\"" + text +
             "\" is not a relative path inside the folder of the file (no absolute path, "
             "no '..')");
  return text;
}

}  // namespace defrecon
