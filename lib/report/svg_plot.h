#pragma once

#include <string>
#include <vector>

namespace defrecon {

// Plots as inline SVG, drawn here so the report needs no plotting script: text, lines and
// circles styled by the report's CSS (classes plot, axis, grid, bar, point, flagged).

struct BarValue {
  std::string label;
  double value = 0;
  std::string note;  // printed after the bar ("1.2 s, 34%")
};

// Horizontal bars, one a row, scaled to the largest value; empty input gives "".
std::string SvgBarChart(const std::vector<BarValue>& bars, const std::string& title);

struct ScatterPoint {
  double x = 0, y = 0;
  std::string label;     // the point's tooltip
  std::string link;      // the point links there when not empty
  bool flagged = false;  // drawn apart (e.g. a doubtful object)
};

struct PlotAxis {
  std::string title;
  // Logarithmic when every value is positive and they span a factor of 30 or more.
  bool allow_log = false;
  // > 0: the axis spans [0, max] when the values lie in it (a confidence: [0, 1]).
  double max = 0;
};

// Points over two axes with ticks at round values; a legend names `flagged_name` when any
// point is flagged. Empty input gives "".
std::string SvgScatterPlot(const std::vector<ScatterPoint>& points, const PlotAxis& x,
                           const PlotAxis& y, const std::string& title,
                           const std::string& flagged_name);

}  // namespace defrecon
