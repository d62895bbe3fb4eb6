#pragma once

#include <vector>

namespace defrecon {

// The upper median (element size / 2 in sorted order) of `values`; 0 when empty.
double Median(std::vector<double> values);

}  // namespace defrecon
