#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace defrecon {

// The HTML report of a batch folder OUT (pipelines/reconstruct.mk's): a folder that opens
// from disk (file://, no server, no network) with
//   index.html          the photos (overlay thumbnails, objects with confidence and verdict,
//                       rejected count, time), the accepted objects, the failed photos with
//                       their errors, plots of the time by stage and of inliers against the
//                       error (with an evaluation), the confidence or the reprojection RMS;
//   photos/<stem>.html  the overlay, each object's mesh in a three.js viewer (coloured by
//                       per-vertex quality when the PLY has it), its figures, the rejected
//                       hypotheses with their reasons;
//   objects.html        with a database: its objects' textures, kinds, materials, models;
//   assets/             three.js, its OrbitControls, the viewer and the style sheet.
// Meshes are classic scripts of base64 arrays and images JPEG thumbnails: Chromium refuses
// fetch() and ES modules to file:// pages, and the report stays small beside the batch.

struct ReportInputs {
  std::filesystem::path out;         // the batch: OUT/summary.json, OUT/<stem>/
  std::filesystem::path database;    // empty: no objects.html
  std::filesystem::path evaluation;  // 'evaluate --write-json' file; empty: no errors
  std::filesystem::path assets;      // the web assets (FindReportAssets)
};

struct ReportStats {
  size_t photos = 0, failed = 0, objects = 0, database_objects = 0;
  uintmax_t bytes = 0;        // of the report folder
  uintmax_t shown_bytes = 0;  // of the batch's meshes (PLY) and overlays it shows
  double ratio() const { return shown_bytes ? static_cast<double>(bytes) / shown_bytes : 0; }
};

// The files of the web assets, which the build puts beside the tools (npm, then
// lib/report/CMakeLists.txt) and the installation under <prefix>/share/defrecon/report.
inline constexpr const char* kReportAssetFiles[] = {"three.min.js", "OrbitControls.js",
                                                    "three-LICENSE", "viewer.js", "report.css"};

// <folder of the running executable>/../share/defrecon/report, checked: fails naming the
// first missing file and how the build makes it.
std::filesystem::path FindReportAssets();
void CheckReportAssets(const std::filesystem::path& assets);

// Writes the report of `inputs.out` into `dir`: built in a temporary sibling and swapped in
// at the end, so `dir` is the previous report or the complete new one, never half of one.
// A `dir` that exists and is not a report (no .defrecon-report inside) is refused, as are a
// missing or invalid summary, result, mesh, database or evaluation file, each named.
// Progress on stderr, per photo; the photos are read in parallel (util/parallel.h's limit).
ReportStats WriteBatchReport(const ReportInputs& inputs, const std::filesystem::path& dir);

}  // namespace defrecon
