#pragma once

#include <string>

namespace defrecon {

// The checks behind the option structs' Check() (COLMAP's habit): the library validates its
// own options at its entry points, so callers other than the tools (benchmarks, tests) cannot
// skip what the command lines check. Each fails (defrecon::Error) with
// "<where>: <field>: expected <what>, got <value>"; `where` names the struct, `field` the
// member. NaN and infinities are refused by all but CheckOption.

// Fails with the message above unless `ok`.
void CheckOption(bool ok, const char* where, const char* field, const std::string& expected,
                 double value);
void CheckFinite(const char* where, const char* field, double value);
void CheckAtLeast(const char* where, const char* field, double value, double min);
void CheckPositive(const char* where, const char* field, double value);  // > 0
// min <= value <= max
void CheckInRange(const char* where, const char* field, double value, double min, double max);

}  // namespace defrecon
