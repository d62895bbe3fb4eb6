#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "objectdb/object_database.h"
#include "recognition/hypotheses_file.h"
#include "warp/detect.h"
#include "warp/warp_file.h"

namespace defrecon {

// detect-warp over a batch of photo folders OUT/<stem>/ (hypotheses.json and features.feat
// written by recognize): each photo loaded once, each object once, then one DetectWarp per
// hypothesis.

struct WarpPhoto {
  std::filesystem::path dir;
  HypothesesFile hypotheses;
  QueryFeatures query;      // not read when up to date
  bool up_to_date = false;  // warps/ is newer than every input: nothing to redo
};

// Fails naming the missing or inconsistent file. Unless `force`, a folder whose warps/ is
// newer than hypotheses.json, the features and the database `db` is only marked up to date.
WarpPhoto LoadWarpPhoto(const std::filesystem::path& dir, const std::filesystem::path& db,
                        bool force);

// The objects the photos hypothesise, each prepared once (its index built once) and shared
// by every photo; searching them concurrently is safe.
class BatchObjects {
 public:
  BatchObjects(const ObjectDatabase& db, const std::vector<const HypothesesFile*>& photos,
               const DetectOptions& options);
  // DetectWarp of one hypothesis, or its rejection with the reason: not worth matching
  // (ReasonNotToMatch), its object not in the database, or an error while matching.
  WarpResult Detect(const QueryFeatures& query, const Hypothesis& hypothesis) const;

 private:
  DetectOptions options_;
  std::map<std::string, std::unique_ptr<PreparedObject>> objects_;
  std::map<std::string, std::string> absent_;  // name -> why it is not in the database
};

// " graffiti accepted (120 inliers) box rejected (3 inliers)", or " no hypotheses".
std::string DescribeWarps(const std::vector<WarpResult>& results);

}  // namespace defrecon
