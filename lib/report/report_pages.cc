#include "report/report_pages.h"

#include <cmath>
#include <set>

#include "report/html.h"
#include "report/svg_plot.h"
#include "util/version.h"

namespace defrecon {

namespace fs = std::filesystem;

double ReportPhoto::total_ms() const {
  double total = 0;
  for (const auto& [stage, ms] : result.timings_ms) total += ms;
  return total;
}

fs::path PhotoPagePath(const std::string& stem) { return fs::path("photos") / (stem + ".html"); }

namespace {

// A figure of result.json for people: numbers to 4 digits, arrays and objects inline; at the
// top, an object's fields one a line.
std::string FigureText(const Json& v, bool top = false) {
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  if (v.is_number()) return FormatNumber(v.get<double>());
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "-";
  if (top && v.is_object()) {
    std::string lines;
    for (auto it = v.begin(); it != v.end(); ++it)
      lines += (lines.empty() ? "" : "\n") + it.key() + ": " + FigureText(it.value());
    return lines;
  }
  std::string text = v.is_array() ? "[" : "{";
  bool first = true;
  for (auto it = v.begin(); it != v.end(); ++it) {
    if (!first) text += ", ";
    first = false;
    if (v.is_object()) text += it.key() + ": ";
    text += FigureText(it.value());
  }
  return text + (v.is_array() ? "]" : "}");
}

// The page's start: `root` leads from the page's folder to the report's ("" or "../").
std::string Head(const std::string& title, const std::string& root) {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
         "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
         "<title>" +
         EscapeHtml(title) +
         "</title>\n<link rel=\"icon\" href=\"data:,\">\n"
         "<link rel=\"stylesheet\" href=\"" +
         root + "assets/report.css\">\n</head>\n<body>\n";
}

std::string Nav(const ReportContent& c, const std::string& root, const std::string& extra = "") {
  std::string nav = "<nav><a href=\"" + root + kIndexPage + "\">Batch</a>";
  if (c.with_database) nav += " <a href=\"" + root + kObjectsPage + "\">Objects</a>";
  return nav + extra + "</nav>\n";
}

std::string Foot() {
  return "<footer>defrecon " + std::string(kVersion) +
         " &middot; report written by <code>report</code></footer>\n";
}

// A link from a page in `page_dir` (relative to the report) to a file of the batch.
std::string BatchLink(const ReportContent& c, const fs::path& page_dir, const fs::path& file,
                      const std::string& text) {
  return "<a href=\"" + EscapeHtml(RelativeUrl(c.report_dir / page_dir, file)) + "\">" +
         EscapeHtml(text) + "</a>";
}

std::string InReport(const std::string& root, const fs::path& relative) {
  return EscapeHtml(root + UrlPath(relative));
}

// A file of the report from a photo's page (in photos/).
std::string FromPhotoPage(const fs::path& relative) {
  return EscapeHtml(UrlPath(relative.lexically_relative("photos")));
}

// A string field of an object's further figures ("-" when absent or not a string).
std::string ExtraString(const Json& extra, const char* key) {
  const auto it = extra.find(key);
  return it != extra.end() && it->is_string() ? it->get<std::string>() : "-";
}

std::string ObjectAnchor(const std::string& name) { return "obj-" + name; }

std::string ConfidenceText(const ReportObject& o) {
  return o.confidence ? FormatFixed(*o.confidence, 2) : "-";
}

std::string VerdictBadge(const ReportObject& o) {
  if (o.verdict.empty()) return "";
  return " <span class=\"badge " + std::string(o.doubtful() ? "doubtful" : "good") + "\">" +
         EscapeHtml(o.verdict) + "</span>";
}

std::string ErrorText(const ReportObject& o) {
  return o.error ? FormatFixed(o.error->rmse_percent, 2) + "%" : "-";
}

// The stages in the order the tools ran them (first seen in a result), then any others.
std::vector<std::string> StageOrder(const ReportContent& c) {
  std::vector<std::string> order;
  std::set<std::string> seen;
  for (const ReportPhoto& p : c.photos)
    for (const auto& [stage, ms] : p.result.timings_ms)
      if (seen.insert(stage).second) order.push_back(stage);
  for (const auto& [stage, ms] : c.summary.mean_per_photo_ms)
    if (seen.insert(stage).second) order.push_back(stage);
  return order;
}

std::string StagePlot(const std::vector<std::pair<std::string, double>>& stages,
                      const std::string& title) {
  double total = 0;
  for (const auto& [stage, ms] : stages) total += ms;
  std::vector<BarValue> bars;
  for (const auto& [stage, ms] : stages)
    bars.push_back({stage, ms,
                    FormatDuration(ms) + (total > 0 ? ", " + FormatFixed(100 * ms / total, 0) + "%"
                                                    : std::string())});
  return SvgBarChart(bars, title);
}

// What the plot of the objects puts against their inliers: the measured error, else the
// confidence, else the reprojection RMS (today's results have no confidence).
std::string InliersPlot(const ReportContent& c, std::string* caption) {
  bool any_error = false, any_confidence = false;
  for (const ReportPhoto& p : c.photos)
    for (const ReportObject& o : p.objects) {
      any_error |= o.error.has_value();
      any_confidence |= o.confidence.has_value();
    }
  const char* y_title = any_error        ? "RMSE, % of the template diagonal"
                        : any_confidence ? "confidence"
                                         : "reprojection RMS (px)";
  std::vector<ScatterPoint> points;
  for (const ReportPhoto& p : c.photos)
    for (const ReportObject& o : p.objects) {
      double y = o.result.reprojection_rms_px;
      if (any_error) {
        if (!o.error) continue;
        y = o.error->rmse_percent;
      } else if (any_confidence) {
        if (!o.confidence) continue;
        y = *o.confidence;
      }
      points.push_back({static_cast<double>(o.result.inliers), y,
                        p.stem + " / " + o.result.name + ": " + std::to_string(o.result.inliers) +
                            " inliers, " + y_title + " " + FormatNumber(y),
                        UrlPath(PhotoPagePath(p.stem)) + "#" + ObjectAnchor(o.result.name),
                        o.doubtful()});
    }
  *caption =
      std::string("Inliers against ") +
      (any_error
           ? "the error measured against the ground truth (" + EscapeHtml(c.evaluation_name) + ")"
       : any_confidence ? "confidence"
                        : "reprojection RMS (no confidence in these results, no --evaluation)") +
      ", one point per accepted object; click a point for its photo.";
  return SvgScatterPlot(points, {"inliers", true},
                        {y_title, false, any_confidence && !any_error ? 1.0 : 0.0},
                        "inliers against " + std::string(y_title), "doubtful");
}

std::string Counts(const BatchSummary& s) {
  const auto item = [](const std::string& name, const std::string& value) {
    return "<div><dt>" + name + "</dt><dd>" + value + "</dd></div>";
  };
  return "<dl class=\"counts\">" + item("photos", std::to_string(s.photos)) +
         item("with results", std::to_string(s.photos_with_results)) +
         item("with objects", std::to_string(s.photos_with_objects)) +
         item("objects accepted", std::to_string(s.objects_accepted)) +
         item("hypotheses rejected", std::to_string(s.hypotheses_rejected)) +
         item("failed", std::to_string(s.failed.size())) + "</dl>\n";
}

std::string PhotoRow(const ReportContent& c, const ReportPhoto& p) {
  const std::string page = InReport("", PhotoPagePath(p.stem));
  std::string row = "<tr data-photo=\"" + EscapeHtml(p.stem) + "\"><td>";
  if (!p.thumbnail.empty())
    row += "<a href=\"" + page + "\"><img class=\"thumb\" src=\"" + InReport("", p.thumbnail) +
           "\" alt=\"overlay of " + EscapeHtml(p.stem) + "\"></a>";
  row += "</td><td><a href=\"" + page + "\">" + EscapeHtml(p.stem) + "</a></td><td>";
  if (p.objects.empty()) row += "<span class=\"none\">no object</span>";
  for (const ReportObject& o : p.objects) {
    row += "<div class=\"found" + std::string(o.doubtful() ? " doubtful" : "") + "\"><a href=\"" +
           page + "#" + ObjectAnchor(o.result.name) + "\">" + EscapeHtml(o.result.name) + "</a>";
    if (o.confidence) row += " <span class=\"confidence\">" + ConfidenceText(o) + "</span>";
    row += VerdictBadge(o);
    if (o.error) row += " <span class=\"error-figure\">" + ErrorText(o) + "</span>";
    row += "</div>";
  }
  std::string stages;
  for (const auto& [stage, ms] : p.result.timings_ms)
    stages += (stages.empty() ? "" : ", ") + stage + " " + FormatDuration(ms);
  row += "</td><td class=\"num\">" + std::to_string(p.result.rejected.size()) +
         "</td><td class=\"num\" title=\"" + EscapeHtml(stages) + "\">" +
         FormatDuration(p.total_ms()) + "</td><td class=\"links\">" +
         BatchLink(c, "", p.result_file, "result.json");
  if (!p.overlay.empty()) row += " " + BatchLink(c, "", p.overlay_original, "overlay.png");
  return row + "</td></tr>\n";
}

std::string ObjectRow(const ReportContent& c, const ReportPhoto& p, const ReportObject& o) {
  const ResultObject& r = o.result;
  std::string row =
      "<tr data-object=\"" + EscapeHtml(p.stem + "/" + r.name) + "\"" +
      (o.doubtful() ? " class=\"doubtful\"" : "") + "><td><a href=\"" +
      InReport("", PhotoPagePath(p.stem)) + "\">" + EscapeHtml(p.stem) + "</a></td><td><a href=\"" +
      InReport("", PhotoPagePath(p.stem)) + "#" + ObjectAnchor(r.name) + "\">" +
      EscapeHtml(r.name) + "</a></td><td>" + EscapeHtml(r.kind) + "</td><td>" +
      EscapeHtml(ExtraString(r.extra, "deformation")) + "</td><td class=\"num\">" +
      std::to_string(r.inliers) + " / " + std::to_string(r.matches) + "</td><td class=\"num\">" +
      FormatFixed(r.reprojection_rms_px, 2) + "</td><td class=\"num\">" + ConfidenceText(o) +
      "</td><td>" + VerdictBadge(o) + "</td>";
  if (c.evaluated) row += "<td class=\"num\">" + ErrorText(o) + "</td>";
  return row + "</tr>\n";
}

}  // namespace

std::string IndexPage(const ReportContent& c) {
  const BatchSummary& s = c.summary;
  std::string html = Head("Batch report: " + c.out.string(), "") + Nav(c, "");
  html += "<h1>Batch report</h1>\n<p class=\"sub\">" + EscapeHtml(c.out.string()) +
          " &middot; summary of " + EscapeHtml(s.created_at) + " (" +
          BatchLink(c, "", c.out / kSummaryFile, kSummaryFile) + ")</p>\n" + Counts(s);

  html +=
      "<h2 id=\"photos\">Photos</h2>\n<table class=\"photos\"><thead><tr><th>overlay</th>"
      "<th>photo</th><th>objects found (confidence, verdict" +
      std::string(c.evaluated ? ", error" : "") +
      ")</th><th>rejected</th><th>time</th><th>files</th></tr></thead><tbody>\n";
  for (const ReportPhoto& p : c.photos) html += PhotoRow(c, p);
  html += "</tbody></table>\n";

  html += "<h2 id=\"objects\">Accepted objects</h2>\n";
  size_t accepted = 0;
  for (const ReportPhoto& p : c.photos) accepted += p.objects.size();
  if (accepted == 0) {
    html += "<p class=\"none\">No object was accepted.</p>\n";
  } else {
    html +=
        "<table class=\"objects\"><thead><tr><th>photo</th><th>object</th><th>kind</th>"
        "<th>model</th><th>inliers / matches</th><th>reprojection RMS (px)</th>"
        "<th>confidence</th><th>verdict</th>" +
        std::string(c.evaluated ? "<th>error (RMSE, % diagonal)</th>" : "") +
        "</tr></thead><tbody>\n";
    for (const ReportPhoto& p : c.photos)
      for (const ReportObject& o : p.objects) html += ObjectRow(c, p, o);
    html += "</tbody></table>\n";
  }

  html += "<h2 id=\"failed\">Failed photos</h2>\n";
  if (s.failed.empty()) {
    html += "<p class=\"none\">None.</p>\n";
  } else {
    html += "<table class=\"failed\"><thead><tr><th>photo</th><th>error</th></tr></thead><tbody>\n";
    for (const BatchSummary::Failure& f : s.failed)
      html += "<tr data-failed=\"" + EscapeHtml(f.photo) + "\"><td>" + EscapeHtml(f.photo) +
              "</td><td><pre class=\"error\">" + EscapeHtml(f.error) + "</pre></td></tr>\n";
    html += "</tbody></table>\n";
  }

  std::vector<std::pair<std::string, double>> stages;
  for (const std::string& stage : StageOrder(c)) {
    const auto it = s.mean_per_photo_ms.find(stage);
    if (it != s.mean_per_photo_ms.end()) stages.emplace_back(stage, it->second);
  }
  html += "<h2 id=\"plots\">Plots</h2>\n<figure>" +
          StagePlot(stages, "mean time per photo by stage") +
          "<figcaption>Mean time per photo by stage, over the photos with results.</figcaption>"
          "</figure>\n";
  std::string caption;
  const std::string scatter = InliersPlot(c, &caption);
  if (!scatter.empty())
    html += "<figure>" + scatter + "<figcaption>" + caption + "</figcaption></figure>\n";
  return html + Foot() + "</body>\n</html>\n";
}

std::string PhotoPage(const ReportContent& c, size_t index) {
  const ReportPhoto& p = c.photos.at(index);
  const ImageResult& r = p.result;
  const fs::path page_dir = PhotoPagePath(p.stem).parent_path();
  std::string extra;
  if (index > 0)
    extra += " <a href=\"" + FromPhotoPage(PhotoPagePath(c.photos[index - 1].stem)) + "\">&larr; " +
             EscapeHtml(c.photos[index - 1].stem) + "</a>";
  if (index + 1 < c.photos.size())
    extra += " <a href=\"" + FromPhotoPage(PhotoPagePath(c.photos[index + 1].stem)) + "\">" +
             EscapeHtml(c.photos[index + 1].stem) + " &rarr;</a>";
  std::string html = Head(p.stem + ": defrecon report", "../") + Nav(c, "../", extra);
  html += "<h1>" + EscapeHtml(p.stem) + "</h1>\n<p class=\"sub\">" + EscapeHtml(r.image) +
          " &middot; " + std::to_string(r.camera.width) + " &times; " +
          std::to_string(r.camera.height) + " px, camera " + EscapeHtml(r.camera.source) +
          " &middot; " + BatchLink(c, page_dir, p.result_file, "result.json") + "</p>\n";
  if (!p.overlay.empty())
    html += "<figure class=\"overlay\"><a href=\"" +
            EscapeHtml(RelativeUrl(c.report_dir / page_dir, p.overlay_original)) +
            "\"><img src=\"" + FromPhotoPage(p.overlay) + "\" alt=\"overlay of " +
            EscapeHtml(p.stem) +
            "\"></a><figcaption>The accepted objects drawn over the photo (overlay.png; click "
            "for the original).</figcaption></figure>\n";

  const double fov = r.camera.fy() > 1 && r.camera.height > 0
                         ? 2 * std::atan(r.camera.height / (2 * r.camera.fy())) * 180 / M_PI
                         : 50;
  html += "<h2>Objects</h2>\n";
  if (p.objects.empty()) html += "<p class=\"none\">No object was accepted.</p>\n";
  for (const ReportObject& o : p.objects) {
    const ResultObject& ro = o.result;
    html += "<section class=\"object" + std::string(o.doubtful() ? " doubtful" : "") + "\" id=\"" +
            ObjectAnchor(ro.name) + "\" data-object=\"" + EscapeHtml(ro.name) + "\">\n<h3>" +
            EscapeHtml(ro.name) + " <span class=\"kind\">" + EscapeHtml(ro.kind) + "</span>" +
            VerdictBadge(o) + "</h3>\n<div class=\"object-body\">";
    html += "<figure class=\"viewer-box\"><canvas class=\"viewer\" data-mesh=\"" +
            EscapeHtml(ro.name) + "\" data-fov=\"" + FormatNumber(fov) +
            "\" width=\"560\" height=\"420\"></canvas><figcaption>" +
            (o.has_quality ? "<span class=\"quality-scale\"></span> coloured by per-vertex "
                             "quality, 0 (red) to 1 (green)"
                           : std::string("plain shading: no per-vertex quality in this mesh")) +
            ". Drag to orbit, wheel to zoom, right-drag to pan; it starts from the "
            "photo's camera.</figcaption></figure>";
    std::vector<std::pair<std::string, std::string>> figures = {
        {"score", FormatNumber(ro.score)},
        {"inliers / matches", std::to_string(ro.inliers) + " / " + std::to_string(ro.matches)},
        {"reprojection RMS", FormatFixed(ro.reprojection_rms_px, 2) + " px"},
        {"confidence", ConfidenceText(o)},
        {"verdict", o.verdict.empty() ? "-" : o.verdict}};
    if (o.error) {
      figures.push_back({"error (RMSE)", FormatFixed(o.error->rmse_mm, 2) + " mm, " +
                                             FormatFixed(o.error->rmse_percent, 2) +
                                             "% of the diagonal"});
      figures.push_back({"error (median)", FormatFixed(o.error->median_percent, 2) + "%"});
      figures.push_back({"error after the best scale",
                         FormatFixed(o.error->rmse_scale_aligned_percent, 2) + "% (RMSE)"});
    }
    figures.push_back(
        {"mesh", std::to_string(o.vertices) + " vertices, " + std::to_string(o.faces) + " faces"});
    for (auto it = ro.extra.begin(); it != ro.extra.end(); ++it)
      if (it.key() != "confidence" && it.key() != "verdict")
        figures.push_back({it.key(), FigureText(it.value(), true)});
    html += "<table class=\"figures\">";
    for (const auto& [name, value] : figures)
      html += "<tr><th>" + EscapeHtml(name) + "</th><td>" + EscapeHtml(value) + "</td></tr>";
    html += "</table></div>\n<p class=\"links\">" + BatchLink(c, page_dir, o.ply, ro.mesh) +
            " (PLY in the batch folder)</p>\n</section>\n";
  }

  html += "<h2>Rejected hypotheses</h2>\n";
  if (r.rejected.empty()) {
    html += "<p class=\"none\">None.</p>\n";
  } else {
    html +=
        "<table class=\"rejected\"><thead><tr><th>object</th><th>reason</th><th>figures</th>"
        "</tr></thead><tbody>\n";
    for (const RejectedHypothesis& h : r.rejected) {
      std::string figures;
      for (auto it = h.extra.begin(); it != h.extra.end(); ++it)
        figures += (figures.empty() ? "" : ", ") + it.key() + " " + FigureText(it.value());
      html += "<tr data-rejected=\"" + EscapeHtml(h.name) + "\"><td>" + EscapeHtml(h.name) +
              "</td><td>" + EscapeHtml(h.reason) + "</td><td>" + EscapeHtml(figures) +
              "</td></tr>\n";
    }
    html += "</tbody></table>\n";
  }
  html += "<h2>Time by stage</h2>\n<figure>" +
          StagePlot(r.timings_ms, "time of " + p.stem + " by stage") + "<figcaption>" +
          FormatDuration(p.total_ms()) + " in all.</figcaption></figure>\n" + Foot();
  if (!p.objects.empty()) {
    html +=
        "<script src=\"../assets/three.min.js\"></script>\n"
        "<script src=\"../assets/OrbitControls.js\"></script>\n";
    for (const ReportObject& o : p.objects)
      html += "<script src=\"" + FromPhotoPage(o.mesh_script) + "\"></script>\n";
    html += "<script src=\"../assets/viewer.js\"></script>\n";
  }
  return html + "</body>\n</html>\n";
}

std::string ObjectsPage(const ReportContent& c) {
  std::string html = Head("Objects: " + c.database_name, "") + Nav(c, "");
  html += "<h1>Objects of the database</h1>\n<p class=\"sub\">" + EscapeHtml(c.database_name) +
          " &middot; " + std::to_string(c.database_objects.size()) + " object(s)</p>\n";
  html +=
      "<table class=\"db-objects\"><thead><tr><th>texture</th><th>name</th><th>kind</th>"
      "<th>material</th><th>deformation model</th><th>size</th><th>accepted in this batch"
      "</th><th>notes</th></tr></thead><tbody>\n";
  for (const ReportDatabaseObject& d : c.database_objects) {
    const ObjectRecord& r = d.record;
    std::string model = ToString(r.deformation.kind);
    if (r.deformation.stiffness) model += ", stiffness " + FormatNumber(*r.deformation.stiffness);
    std::string size = "-";
    if (r.width_mm && r.height_mm)
      size = FormatNumber(*r.width_mm) + " &times; " + FormatNumber(*r.height_mm) + " mm";
    if (r.extent_mm) size = FormatNumber(*r.extent_mm) + " mm across";
    html += "<tr data-db-object=\"" + EscapeHtml(r.name) + "\"><td>";
    if (!d.texture.empty())
      html += "<img class=\"thumb\" src=\"" + InReport("", d.texture) + "\" alt=\"texture of " +
              EscapeHtml(r.name) + "\">";
    else
      html += "<span class=\"none\">no texture</span>";
    html += "</td><td>" + EscapeHtml(r.name) + "</td><td>" + EscapeHtml(ToString(r.kind)) +
            "</td><td>" + EscapeHtml(r.material) + "</td><td>" + EscapeHtml(model) + "</td><td>" +
            size + "</td><td class=\"num\">" + std::to_string(d.detections) + "</td><td>" +
            EscapeHtml(r.notes) + "</td></tr>\n";
  }
  return html + "</tbody></table>\n" + Foot() + "</body>\n</html>\n";
}

}  // namespace defrecon
