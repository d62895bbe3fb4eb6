#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "util/json_io.h"

namespace defrecon {

// OUT/summary.json of a batch (schemas/summary.schema.json), the one reader and writer of the
// format.
struct BatchSummary {
  struct Photo {
    std::string photo;                 // the stem
    std::vector<std::string> objects;  // accepted, in result.json's order
    size_t rejected = 0;
    std::map<std::string, double> timings_ms;  // per stage
  };
  struct Failure {
    std::string photo, error;  // a photo without a readable result
  };
  std::string out;         // the batch folder, absolute
  std::string created_at;  // ISO 8601 UTC
  size_t photos = 0;
  int photos_with_results = 0, photos_with_objects = 0;
  int objects_accepted = 0, hypotheses_rejected = 0;
  std::map<std::string, int> objects;                         // accepted detections per object name
  std::map<std::string, double> total_ms, mean_per_photo_ms;  // per stage
  std::vector<Failure> failed;
  std::vector<Photo> per_photo;  // the photos with results, by stem
};

// The summary of the result folders OUT/<stem>/ of `stems` (empty: every sub-folder of
// `out`), read as typed results (ReadResultFolder); a folder that cannot be read is listed
// under failed.
BatchSummary SummarizeBatch(const std::filesystem::path& out,
                            const std::vector<std::string>& stems);

// One line per photo ("<stem>: <objects>" or "<stem>: no object"), then the totals, for the
// terminal.
std::vector<std::string> SummaryLines(const BatchSummary& summary);

Json SummaryToJson(const BatchSummary& summary);
// Validates the fields the writer writes; `where` names the file in errors.
BatchSummary SummaryFromJson(const Json& j, const std::string& where);

constexpr const char* kSummaryFile = "summary.json";
// OUT/summary.json, written atomically.
void WriteBatchSummary(const std::filesystem::path& out, const BatchSummary& summary);
BatchSummary ReadBatchSummary(const std::filesystem::path& out);

}  // namespace defrecon
