#pragma once

#include <vector>

namespace defrecon {

// The upper median (element size / 2 in sorted order) of `values`; 0 when empty.
double Median(std::vector<double> values);
// The element floor(q (size - 1)) in sorted order of `values`, q in [0, 1]; 0 when empty.
double Quantile(std::vector<double> values, double q);

// Spearman's rank correlation of paired samples (ties take their mean rank); 0 when fewer
// than two pairs or either side is constant.
double SpearmanCorrelation(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace defrecon
