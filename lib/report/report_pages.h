#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "model/object_model.h"
#include "reconstruction/batch_summary.h"
#include "results/evaluation.h"
#include "results/result_file.h"

namespace defrecon {

// What the report's pages show, gathered by batch_report.cc; the pages are made from it
// alone. Paths inside the report are relative to its folder; files of the batch itself
// (result.json, PLY, overlay.png) are linked where they are, relative to `report_dir`.

struct ReportObject {
  ResultObject result;
  std::optional<double> confidence;  // extra["confidence"], when written
  std::string verdict;               // extra["verdict"] ("good", "doubtful"), "" when not
  bool has_quality = false;          // the mesh has per-vertex quality
  size_t vertices = 0, faces = 0;
  std::optional<EvaluatedError> error;  // with --evaluation, when evaluated
  std::filesystem::path mesh_script;    // its viewer's data, in the report
  std::filesystem::path ply;            // the batch's mesh, absolute
  bool doubtful() const { return verdict == "doubtful"; }
};

struct ReportPhoto {
  std::string stem;
  ImageResult result;
  std::vector<ReportObject> objects;
  std::filesystem::path overlay, thumbnail;  // in the report; empty without overlay.png
  std::filesystem::path overlay_original;    // OUT/<stem>/overlay.png, absolute
  std::filesystem::path result_file;         // OUT/<stem>/result.json, absolute
  double total_ms() const;
};

struct ReportDatabaseObject {
  ObjectRecord record;
  std::filesystem::path texture;  // thumbnail in the report; empty without texture
  int detections = 0;             // accepted in this batch
};

struct ReportContent {
  std::filesystem::path report_dir;  // where the report will be, absolute
  std::filesystem::path out;         // the batch folder, absolute
  BatchSummary summary;
  std::vector<ReportPhoto> photos;  // those with results, in the summary's order
  bool evaluated = false;           // --evaluation given
  std::string evaluation_name;
  bool with_database = false;  // --db given: objects.html
  std::string database_name;
  std::vector<ReportDatabaseObject> database_objects;
};

// Files of the report's pages.
constexpr const char* kIndexPage = "index.html";
constexpr const char* kObjectsPage = "objects.html";
std::filesystem::path PhotoPagePath(const std::string& stem);  // photos/<stem>.html

std::string IndexPage(const ReportContent& content);
std::string PhotoPage(const ReportContent& content, size_t photo);
std::string ObjectsPage(const ReportContent& content);

}  // namespace defrecon
