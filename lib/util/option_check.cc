#include "util/option_check.h"

#include <cmath>
#include <cstdio>

#include "util/error.h"

namespace defrecon {

namespace {

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", value);
  return text;
}

}  // namespace

void CheckOption(bool ok, const char* where, const char* field, const std::string& expected,
                 double value) {
  if (!ok) Fail(where, field, "expected " + expected + ", got " + Number(value));
}

void CheckFinite(const char* where, const char* field, double value) {
  CheckOption(std::isfinite(value), where, field, "a finite number", value);
}

void CheckAtLeast(const char* where, const char* field, double value, double min) {
  CheckOption(std::isfinite(value) && value >= min, where, field, "at least " + Number(min), value);
}

void CheckPositive(const char* where, const char* field, double value) {
  CheckOption(std::isfinite(value) && value > 0, where, field, "a number > 0", value);
}

void CheckInRange(const char* where, const char* field, double value, double min, double max) {
  CheckOption(std::isfinite(value) && value >= min && value <= max, where, field,
              "a number in [" + Number(min) + ", " + Number(max) + "]", value);
}

}  // namespace defrecon
