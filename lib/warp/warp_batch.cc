#include "warp/warp_batch.h"

#include "features/feature_file.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {

namespace {

fs::file_time_type Mtime(const fs::path& p) { return fs::last_write_time(p); }

// The warps are newer than every input.
bool UpToDate(const fs::path& dir, const fs::path& features, const fs::path& db) {
  RemoveDeadTemporaries(dir);  // a killed run's warps folder, also when these are up to date
  const fs::path warps = dir / "warps";
  std::error_code ec;
  if (!fs::is_directory(warps, ec)) return false;
  const auto t = Mtime(warps);
  return t >= Mtime(dir / "hypotheses.json") && t >= Mtime(features) && t >= Mtime(db);
}

}  // namespace

WarpPhoto LoadWarpPhoto(const fs::path& dir, const fs::path& db, bool force) {
  WarpPhoto p;
  p.dir = dir;
  const fs::path hyp = dir / "hypotheses.json";
  if (!fs::exists(hyp)) Fail(hyp.string(), "", "missing; run recognize on the photo first");
  p.hypotheses = ReadHypothesesFile(hyp);
  const fs::path feat = FeaturesPath(hyp, p.hypotheses);
  if (!fs::exists(feat)) Fail(feat.string(), "", "missing; run recognize on the photo first");
  if (!force && UpToDate(dir, feat, db)) {
    p.up_to_date = true;
    return p;
  }
  Features f = ReadFeatureFile(feat);
  if (static_cast<int>(f.size()) != p.hypotheses.num_features)
    Fail(feat.string(), "",
         "holds " + std::to_string(f.size()) + " features but " + hyp.string() + " says " +
             std::to_string(p.hypotheses.num_features) + " (rerun recognize)");
  p.query = PrepareQuery(std::move(f), p.hypotheses.camera);
  return p;
}

BatchObjects::BatchObjects(const ObjectDatabase& db,
                           const std::vector<const HypothesesFile*>& photos,
                           const DetectOptions& options)
    : options_(options) {
  options_.Check();
  for (const HypothesesFile* p : photos) {
    for (const Hypothesis& h : p->hypotheses) {
      if (objects_.count(h.name) || absent_.count(h.name)) continue;
      if (!ReasonNotToMatch(h, options_).empty()) continue;
      const std::optional<ObjectRecord> record = db.FindObject(h.name);
      if (!record) {
        absent_[h.name] = "object \"" + h.name + "\" is not in the database " + db.path().string();
        continue;
      }
      objects_[h.name] = PrepareObject(db, *record, options_.match);
    }
  }
}

WarpResult BatchObjects::Detect(const QueryFeatures& query, const Hypothesis& h) const {
  const int n = static_cast<int>(query.features.size());
  if (const std::string why = ReasonNotToMatch(h, options_); !why.empty())
    return RejectedHypothesis(h, n, why);
  if (absent_.count(h.name)) return RejectedHypothesis(h, n, absent_.at(h.name));
  try {
    return DetectWarp(*objects_.at(h.name), query, h, options_);
  } catch (const Error& e) {
    return RejectedHypothesis(h, n, e.what());
  }
}

std::string DescribeWarps(const std::vector<WarpResult>& results) {
  std::string summary;
  for (const WarpResult& r : results)
    summary += " " + r.name + (r.status == WarpStatus::kAccepted ? " accepted (" : " rejected (") +
               std::to_string(r.inliers.size()) + " inliers)";
  return summary.empty() ? " no hypotheses" : summary;
}

}  // namespace defrecon
