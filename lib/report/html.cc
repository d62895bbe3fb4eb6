#include "report/html.h"

#include <cctype>
#include <cmath>
#include <cstdio>

#include "util/files.h"

namespace defrecon {

std::string EscapeHtml(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string UrlPath(const std::filesystem::path& relative) {
  std::string url;
  for (const auto& part : relative) {
    if (!url.empty()) url += '/';
    url += PercentEncode(part.string());
  }
  return url;
}

std::string RelativeUrl(const std::filesystem::path& from, const std::filesystem::path& to) {
  const auto absolute = [](const std::filesystem::path& p) {
    return std::filesystem::absolute(p).lexically_normal();
  };
  return UrlPath(absolute(to).lexically_relative(absolute(from)));
}

std::string FormatFixed(double value, int decimals) {
  if (std::isnan(value)) return "-";
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", decimals, value);
  return text;
}

std::string FormatNumber(double value, int digits) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*g", digits, std::abs(value) < 1e-12 ? 0.0 : value);
  return text;
}

std::string FormatDuration(double ms) {
  char text[64];
  if (ms < 1000) {
    std::snprintf(text, sizeof(text), "%.0f ms", ms);
  } else if (ms < 60000) {
    std::snprintf(text, sizeof(text), "%.*f s", ms < 10000 ? 2 : 1, ms / 1000);
  } else {
    const long s = std::lround(ms / 1000);
    std::snprintf(text, sizeof(text), "%ld min %02ld s", s / 60, s % 60);
  }
  return text;
}

std::string FormatBytes(uintmax_t bytes) {
  char text[64];
  if (bytes < 1000) {
    std::snprintf(text, sizeof(text), "%ju B", bytes);
  } else {
    const char* unit = bytes < 1000000 ? "KB" : bytes < 1000000000 ? "MB" : "GB";
    const double scale = bytes < 1000000 ? 1e3 : bytes < 1000000000 ? 1e6 : 1e9;
    std::snprintf(text, sizeof(text), "%.1f %s", bytes / scale, unit);
  }
  return text;
}

}  // namespace defrecon
