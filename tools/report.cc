// report: the HTML report of a batch folder (pipelines/reconstruct.mk's OUT), to open from
// disk in a browser: photos, objects in 3D, failures, plots (lib/report/batch_report.h).
#include <cstdio>

#include "common/tool_main.h"
#include "report/batch_report.h"
#include "report/html.h"
#include "util/files.h"
#include "util/progress.h"

using namespace defrecon;

int main(int argc, char** argv) {
  std::string out, db, evaluation, report_dir, assets;
  return RunTool(
      "report",
      "Writes the HTML report of a batch folder OUT (OUT/summary.json and OUT/<stem>/ of "
      "pipelines/reconstruct.mk) into OUT/report (-o): index.html lists the photos with "
      "thumbnails of their overlays, the objects found with their confidence and verdict, the "
      "rejected hypotheses, the times and the failed photos with their errors, with plots of "
      "the time by stage and of inliers against the error (--evaluation), the confidence or "
      "the reprojection RMS; one page per photo shows its overlay, each object's mesh in an "
      "interactive 3D viewer (three.js) and its figures; objects.html (--db) the database's "
      "objects. The folder is self-contained and opens from disk (file://, no server, no "
      "network); it replaces an earlier report as a whole at the end.",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("out", out, "Batch folder OUT")->required()->check(CLI::ExistingDirectory);
        app.add_option("--db", db, "Object database of the batch: adds objects.html");
        app.add_option("--evaluation", evaluation,
                       "'evaluate OUT GT --write-json' file: adds each object's error");
        app.add_option("-o,--output", report_dir, "Report folder (default OUT/report)");
        app.add_option("--assets", assets,
                       "three.js and the viewer (default: <tool>/../share/defrecon/report)");
      },
      [&]() {
        const ReportInputs inputs{out, db, evaluation,
                                  assets.empty() ? FindReportAssets() : fs::path(assets)};
        const fs::path dir = report_dir.empty() ? fs::path(out) / "report" : fs::path(report_dir);
        const ReportStats s = WriteBatchReport(inputs, dir);
        Info("report: " + (dir / "index.html").string() + ": " + std::to_string(s.photos) +
             " photo(s), " + std::to_string(s.failed) + " failed, " + std::to_string(s.objects) +
             " object(s); " + FormatBytes(s.bytes) + ", " + FormatFixed(s.ratio(), 2) + " x the " +
             FormatBytes(s.shown_bytes) + " of the meshes and overlays it shows");
        return 0;
      });
}
