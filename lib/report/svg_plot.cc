#include "report/svg_plot.h"

#include <algorithm>
#include <cmath>

#include "report/html.h"

namespace defrecon {

namespace {

// A mapping of data values onto [0, 1] and the round values to mark on it.
struct Scale {
  bool log = false;
  double lo = 0, hi = 1;  // in data units (log: positive)
  std::vector<double> ticks;

  double operator()(double v) const {
    if (log) return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
    return (v - lo) / (hi - lo);
  }
};

// 1, 2 or 5 times a power of ten, at least `raw`.
double RoundStep(double raw) {
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0})
    if (m * power >= raw * (1 - 1e-9)) return m * power;
  return 10 * power;
}

Scale MakeScale(const std::vector<double>& values, const PlotAxis& axis) {
  Scale s;
  const auto [min_it, max_it] = std::minmax_element(values.begin(), values.end());
  const double min = *min_it, max = *max_it;
  if (axis.max > 0 && min >= 0 && max <= axis.max) {
    s.hi = axis.max;
    const double step = RoundStep(s.hi / 5);
    for (double t = 0; t <= s.hi + step * 1e-6; t += step) s.ticks.push_back(t);
    return s;
  }
  if (axis.allow_log && min > 0 && max / min >= 30) {
    s.log = true;
    s.lo = std::pow(10.0, std::floor(std::log10(min)));
    s.hi = std::pow(10.0, std::ceil(std::log10(max)));
    if (s.hi <= s.lo) s.hi = s.lo * 10;
    for (double decade = s.lo; decade <= s.hi * (1 + 1e-9); decade *= 10)
      for (const double m : {1.0, 2.0, 5.0})
        if (m * decade <= s.hi * (1 + 1e-9)) s.ticks.push_back(m * decade);
    return s;
  }
  s.lo = std::min(0.0, min);
  s.hi = max > s.lo ? max : s.lo + 1;
  const double step = RoundStep((s.hi - s.lo) / 5);
  s.lo = std::floor(s.lo / step) * step;
  s.hi = std::ceil(s.hi / step - 1e-9) * step;
  for (double t = s.lo; t <= s.hi + step * 1e-6; t += step) s.ticks.push_back(t);
  return s;
}

}  // namespace

std::string SvgBarChart(const std::vector<BarValue>& bars, const std::string& title) {
  if (bars.empty()) return "";
  constexpr int kLabel = 170, kBar = 300, kRow = 22, kTop = 8, kWidth = 640;
  double max = 0;
  for (const BarValue& b : bars) max = std::max(max, b.value);
  const int height = kTop * 2 + kRow * static_cast<int>(bars.size());
  std::string svg = "<svg class=\"plot bars\" role=\"img\" viewBox=\"0 0 " +
                    std::to_string(kWidth) + " " + std::to_string(height) + "\" width=\"" +
                    std::to_string(kWidth) + "\" height=\"" + std::to_string(height) +
                    "\"><title>" + EscapeHtml(title) + "</title>";
  for (size_t i = 0; i < bars.size(); ++i) {
    const BarValue& b = bars[i];
    const double y = kTop + kRow * static_cast<double>(i);
    const double w = max > 0 ? kBar * std::max(0.0, b.value) / max : 0;
    svg += "<text class=\"label\" x=\"" + std::to_string(kLabel - 6) + "\" y=\"" +
           FormatNumber(y + kRow * 0.68) + "\" text-anchor=\"end\">" + EscapeHtml(b.label) +
           "</text>";
    svg += "<rect class=\"bar\" x=\"" + std::to_string(kLabel) + "\" y=\"" + FormatNumber(y + 3) +
           "\" width=\"" + FormatNumber(std::max(w, 1.0)) + "\" height=\"" +
           std::to_string(kRow - 6) + "\"><title>" + EscapeHtml(b.label + ": " + b.note) +
           "</title></rect>";
    svg += "<text class=\"note\" x=\"" + FormatNumber(kLabel + w + 6) + "\" y=\"" +
           FormatNumber(y + kRow * 0.68) + "\">" + EscapeHtml(b.note) + "</text>";
  }
  return svg + "</svg>";
}

std::string SvgScatterPlot(const std::vector<ScatterPoint>& points, const PlotAxis& x_axis,
                           const PlotAxis& y_axis, const std::string& title,
                           const std::string& flagged_name) {
  if (points.empty()) return "";
  constexpr double kWidth = 640, kHeight = 360, kLeft = 64, kRight = 150, kTop = 16, kBottom = 48;
  const double plot_w = kWidth - kLeft - kRight, plot_h = kHeight - kTop - kBottom;
  std::vector<double> xs, ys;
  bool any_flagged = false;
  for (const ScatterPoint& p : points) {
    xs.push_back(p.x);
    ys.push_back(p.y);
    any_flagged |= p.flagged;
  }
  const Scale sx = MakeScale(xs, x_axis), sy = MakeScale(ys, y_axis);
  const auto px = [&](double v) { return kLeft + plot_w * sx(v); };
  const auto py = [&](double v) { return kTop + plot_h * (1 - sy(v)); };
  std::string svg = "<svg class=\"plot scatter\" role=\"img\" viewBox=\"0 0 " +
                    FormatNumber(kWidth) + " " + FormatNumber(kHeight) + "\" width=\"" +
                    FormatNumber(kWidth) + "\" height=\"" + FormatNumber(kHeight) + "\"><title>" +
                    EscapeHtml(title) + "</title>";
  const auto line = [](double x1, double y1, double x2, double y2, const char* cls) {
    return "<line class=\"" + std::string(cls) + "\" x1=\"" + FormatNumber(x1, 6) + "\" y1=\"" +
           FormatNumber(y1, 6) + "\" x2=\"" + FormatNumber(x2, 6) + "\" y2=\"" +
           FormatNumber(y2, 6) + "\"/>";
  };
  for (const double t : sx.ticks) {
    svg += line(px(t), kTop, px(t), kTop + plot_h, "grid");
    svg += "<text class=\"tick\" x=\"" + FormatNumber(px(t), 6) + "\" y=\"" +
           FormatNumber(kTop + plot_h + 16) + "\" text-anchor=\"middle\">" + FormatNumber(t, 6) +
           "</text>";
  }
  for (const double t : sy.ticks) {
    svg += line(kLeft, py(t), kLeft + plot_w, py(t), "grid");
    svg += "<text class=\"tick\" x=\"" + FormatNumber(kLeft - 6) + "\" y=\"" +
           FormatNumber(py(t) + 4, 6) + "\" text-anchor=\"end\">" + FormatNumber(t, 6) + "</text>";
  }
  svg += line(kLeft, kTop + plot_h, kLeft + plot_w, kTop + plot_h, "axis");
  svg += line(kLeft, kTop, kLeft, kTop + plot_h, "axis");
  svg += "<text class=\"axis-title\" x=\"" + FormatNumber(kLeft + plot_w / 2) + "\" y=\"" +
         FormatNumber(kHeight - 10) + "\" text-anchor=\"middle\">" +
         EscapeHtml(x_axis.title + (sx.log ? " (log scale)" : "")) + "</text>";
  svg += "<text class=\"axis-title\" transform=\"translate(16 " + FormatNumber(kTop + plot_h / 2) +
         ") rotate(-90)\" text-anchor=\"middle\">" +
         EscapeHtml(y_axis.title + (sy.log ? " (log scale)" : "")) + "</text>";
  for (const ScatterPoint& p : points) {
    const std::string mark = "<circle class=\"point" + std::string(p.flagged ? " flagged" : "") +
                             "\" cx=\"" + FormatNumber(px(p.x), 6) + "\" cy=\"" +
                             FormatNumber(py(p.y), 6) + "\" r=\"4.5\"><title>" +
                             EscapeHtml(p.label) + "</title></circle>";
    svg += p.link.empty() ? mark : "<a href=\"" + EscapeHtml(p.link) + "\">" + mark + "</a>";
  }
  if (any_flagged) {
    const double lx = kLeft + plot_w + 16;
    svg += "<circle class=\"point\" cx=\"" + FormatNumber(lx) + "\" cy=\"" +
           FormatNumber(kTop + 8) + "\" r=\"4.5\"/><text class=\"note\" x=\"" +
           FormatNumber(lx + 10) + "\" y=\"" + FormatNumber(kTop + 12) + "\">other</text>";
    svg += "<circle class=\"point flagged\" cx=\"" + FormatNumber(lx) + "\" cy=\"" +
           FormatNumber(kTop + 28) + "\" r=\"4.5\"/><text class=\"note\" x=\"" +
           FormatNumber(lx + 10) + "\" y=\"" + FormatNumber(kTop + 32) + "\">" +
           EscapeHtml(flagged_name) + "</text>";
  }
  return svg + "</svg>";
}

}  // namespace defrecon
