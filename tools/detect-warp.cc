// detect-warp: OUT/<stem>/ (hypotheses.json + features.feat from recognize) -> per hypothesis
// OUT/<stem>/warps/<name>.json: matches, deformable outlier rejection, thin-plate-spline warp
// P -> undistorted photo pixels, accepted or rejected with the reason.
#include <tbb/parallel_for.h>

#include <map>
#include <memory>

#include "common/tool_main.h"
#include "features/feature_file.h"
#include "objectdb/object_database.h"
#include "recognition/hypotheses_file.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"
#include "warp/detect.h"
#include "warp/warp_file.h"

using namespace defrecon;

namespace {

struct Options {
  std::vector<std::string> stems;
  std::string db;
  std::string rejection = "neighbourhood+spline";
  bool force = false;
  DetectOptions detect;
};

struct Photo {
  fs::path dir;
  HypothesesFile hypotheses;
  QueryFeatures query;
  std::vector<WarpResult> results;
  std::string error;
  bool skipped = false;
};

fs::file_time_type Mtime(const fs::path& p) { return fs::last_write_time(p); }

// The warps are newer than every input: nothing to redo (unless --force).
bool UpToDate(const fs::path& dir, const fs::path& features, const fs::path& db) {
  const fs::path warps = dir / "warps";
  std::error_code ec;
  if (!fs::is_directory(warps, ec)) return false;
  const auto t = Mtime(warps);
  return t >= Mtime(dir / "hypotheses.json") && t >= Mtime(features) && t >= Mtime(db);
}

void LoadPhoto(Photo& p, const Options& o) {
  const fs::path hyp = p.dir / "hypotheses.json";
  if (!fs::exists(hyp)) Fail(hyp.string(), "", "missing; run recognize on the photo first");
  p.hypotheses = ReadHypothesesFile(hyp);
  const fs::path feat = FeaturesPath(hyp, p.hypotheses);
  if (!fs::exists(feat)) Fail(feat.string(), "", "missing; run recognize on the photo first");
  if (!o.force && UpToDate(p.dir, feat, o.db)) {
    p.skipped = true;
    return;
  }
  Features f = ReadFeatureFile(feat);
  if (static_cast<int>(f.size()) != p.hypotheses.num_features)
    Fail(feat.string(), "",
         "holds " + std::to_string(f.size()) + " features but " + hyp.string() + " says " +
             std::to_string(p.hypotheses.num_features) + " (rerun recognize)");
  p.query = PrepareQuery(std::move(f), p.hypotheses.camera);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  return RunTool(
      "detect-warp",
      "For every hypothesis recognize left in OUT/<stem>/, matches the object's template "
      "features to the photo's, rejects outliers with a deformable model, fits a "
      "thin-plate-spline warp from the template parameterization to the undistorted photo and "
      "writes OUT/<stem>/warps/<name>.json, accepted or rejected with the reason.",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("stems", o.stems, "Per-photo folders OUT/<stem>/ written by recognize")
            ->required();
        app.add_option("--db", o.db, "Object database")->required()->check(CLI::ExistingFile);
        app.add_option("--min-inliers", o.detect.min_inliers,
                       "Clean matches an object needs to be accepted")
            ->capture_default_str()
            ->check(CLI::Range(3, 1000000));
        app.add_option("--min-word-matches", o.detect.min_word_matches,
                       "Hypotheses with fewer matches inside visual words (recognize) are "
                       "rejected without matching")
            ->capture_default_str()
            ->check(CLI::Range(0, 1000000));
        app.add_flag("--verify-word-matches,!--no-verify-word-matches",
                     o.detect.verify_word_matches,
                     "Reject unmatched the hypotheses whose word matches (from recognize) are "
                     "not geometrically consistent (default: on)");
        app.add_option("--ratio", o.detect.match.ratio, "Lowe's ratio test threshold")
            ->capture_default_str()
            ->check(CLI::Range(0.1, 1.0));
        const std::map<std::string, NeighbourSearch> searches{{"forest", NeighbourSearch::kForest},
                                                              {"flann", NeighbourSearch::kFlann}};
        app.add_option("--matcher", o.detect.match.search,
                       "Nearest-neighbour search: forest (bucketed kd-forest) or flann (OpenCV's)")
            ->transform(CLI::CheckedTransformer(searches))
            ->default_str("forest");
        app.add_option("--checks", o.detect.match.checks, "Descriptors compared per photo feature")
            ->capture_default_str()
            ->check(CLI::Range(1, 100000));
        app.add_option("--trees", o.detect.match.trees, "Randomized kd-trees searched together")
            ->capture_default_str()
            ->check(CLI::Range(1, 64));
        app.add_option("--grid", o.detect.grid_long_side,
                       "Spline centres along the template's longer side")
            ->capture_default_str()
            ->check(CLI::Range(2, 64));
        app.add_option("--rejection", o.rejection,
                       "Outlier rejection: neighbourhood, spline or neighbourhood+spline")
            ->capture_default_str();
        app.add_flag("--force", o.force, "Redo photos whose warps are newer than their inputs");
      },
      [&]() {
        o.detect.rejection.method = ParseRejectionMethod(o.rejection, "--rejection");
        const ObjectDatabase db(o.db, ObjectDatabase::Mode::kReadOnly);
        std::vector<Photo> photos(o.stems.size());
        tbb::parallel_for(size_t{0}, photos.size(), [&](size_t i) {
          photos[i].dir = o.stems[i];
          try {
            LoadPhoto(photos[i], o);
          } catch (const std::exception& e) {
            photos[i].error = e.what();
          }
        });

        // Each object hypothesised anywhere is prepared once (its index built once) and
        // shared by every photo; an object missing from the database is a rejection.
        std::map<std::string, std::unique_ptr<PreparedObject>> objects;
        std::map<std::string, std::string> absent;
        for (const Photo& p : photos) {
          if (!p.error.empty() || p.skipped) continue;
          for (const Hypothesis& h : p.hypotheses.hypotheses) {
            if (objects.count(h.name) || absent.count(h.name)) continue;
            if (!ReasonNotToMatch(h, o.detect).empty()) continue;
            const std::optional<ObjectRecord> record = db.FindObject(h.name);
            if (!record) {
              absent[h.name] = "object \"" + h.name + "\" is not in the database " + o.db;
              continue;
            }
            objects[h.name] = PrepareObject(db, *record, o.detect.match);
          }
        }

        struct Task {
          size_t photo, hypothesis;
        };
        std::vector<Task> tasks;
        for (size_t i = 0; i < photos.size(); ++i) {
          if (!photos[i].error.empty() || photos[i].skipped) continue;
          photos[i].results.resize(photos[i].hypotheses.hypotheses.size());
          for (size_t j = 0; j < photos[i].hypotheses.hypotheses.size(); ++j)
            tasks.push_back({i, j});
        }
        Progress progress("detect-warp", tasks.size());
        tbb::parallel_for(size_t{0}, tasks.size(), [&](size_t t) {
          Photo& p = photos[tasks[t].photo];
          const Hypothesis& h = p.hypotheses.hypotheses[tasks[t].hypothesis];
          WarpResult& r = p.results[tasks[t].hypothesis];
          const int n = static_cast<int>(p.query.features.size());
          if (const std::string why = ReasonNotToMatch(h, o.detect); !why.empty()) {
            r = RejectedHypothesis(h, n, why);
          } else if (absent.count(h.name)) {
            r = RejectedHypothesis(h, n, absent.at(h.name));
          } else {
            try {
              r = DetectWarp(*objects.at(h.name), p.query, h, o.detect);
            } catch (const Error& e) {
              r = RejectedHypothesis(h, n, e.what());
            }
          }
          progress.Step(h.name);
        });
        progress.Done();

        int failed = 0;
        for (Photo& p : photos) {
          if (p.error.empty() && !p.skipped) {
            try {
              ReplaceDirectory(p.dir / "warps", [&](const fs::path& tmp) {
                for (const WarpResult& r : p.results) WriteWarpFile(tmp / WarpFileName(r.name), r);
              });
            } catch (const std::exception& e) {
              p.error = e.what();
            }
          }
          if (!p.error.empty()) {
            std::fprintf(stderr, "detect-warp: error: %s\n", p.error.c_str());
            ++failed;
            continue;
          }
          if (p.skipped) {
            Info("detect-warp: " + p.dir.string() + ": up to date");
            continue;
          }
          std::string summary;
          for (const WarpResult& r : p.results)
            summary += " " + r.name +
                       (r.status == WarpStatus::kAccepted ? " accepted (" : " rejected (") +
                       std::to_string(r.inliers.size()) + " inliers)";
          Info("detect-warp: " + p.dir.string() + ":" +
               (summary.empty() ? " no hypotheses" : summary));
        }
        if (failed) {
          std::fprintf(stderr, "detect-warp: %d of %zu photo(s) failed\n", failed, photos.size());
          return 1;
        }
        return 0;
      });
}
