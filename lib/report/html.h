#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace defrecon {

// Small pieces of the report's HTML: escaping, URLs, numbers for people.

// Text for element content and attribute values: & < > " ' escaped.
std::string EscapeHtml(const std::string& text);

// A relative URL of a relative path: each component percent-encoded but for letters, digits
// and - . _ ~, joined with '/'.
std::string UrlPath(const std::filesystem::path& relative);

// The relative URL from the folder `from` to `to` (both made absolute first).
std::string RelativeUrl(const std::filesystem::path& from, const std::filesystem::path& to);

// printf's %.*f, and "-" for NaN.
std::string FormatFixed(double value, int decimals);
// printf's %.*g: `digits` significant digits, no trailing zeros ("0.25", "1e+06"); -0 as 0.
std::string FormatNumber(double value, int digits = 4);
// "850 ms", "12.3 s", "4 min 05 s".
std::string FormatDuration(double ms);
// "930 B", "12.4 KB", "3.1 MB" (powers of 1000).
std::string FormatBytes(uintmax_t bytes);

}  // namespace defrecon
