// detect-warp: OUT/<stem>/ (hypotheses.json + features.feat from recognize) -> per hypothesis
// OUT/<stem>/warps/<name>.json: matches, deformable outlier rejection, thin-plate-spline warp
// P -> undistorted photo pixels, accepted or rejected with the reason.
#include <tbb/parallel_for.h>

#include <map>

#include "common/tool_main.h"
#include "objectdb/object_database.h"
#include "util/error.h"
#include "util/progress.h"
#include "warp/warp_batch.h"

using namespace defrecon;

namespace {

struct Options {
  std::vector<std::string> stems;
  std::string db;
  std::string rejection = "neighbourhood+spline";
  bool force = false;
  DetectOptions detect;
};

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
        app.add_flag("-f,--force", o.force, "Redo photos whose warps are newer than their inputs");
        app.add_flag("--guided,!--no-guided", o.detect.guided.enabled,
                     "A second matching pass near where the first warp puts the template features "
                     "it left unmatched (default: off)");
        app.add_option("--guided-radius", o.detect.guided.radius_px, "Its window, pixels")
            ->capture_default_str();
      },
      [&]() {
        o.detect.rejection.method = ParseRejectionMethod(o.rejection, "--rejection");
        o.detect.Check();
        const ObjectDatabase db(o.db, ObjectDatabase::Mode::kReadOnly);
        const size_t n = o.stems.size();
        std::vector<WarpPhoto> photos(n);
        std::vector<std::string> errors(n);
        tbb::parallel_for(size_t{0}, n, [&](size_t i) {
          try {
            photos[i] = LoadWarpPhoto(o.stems[i], o.db, o.force);
          } catch (const std::exception& e) {
            errors[i] = e.what();
          }
        });
        // One task per hypothesis of the photos to redo.
        std::vector<const HypothesesFile*> todo;
        std::vector<std::pair<size_t, size_t>> tasks;
        std::vector<std::vector<WarpResult>> results(n);
        for (size_t i = 0; i < n; ++i) {
          if (!errors[i].empty() || photos[i].up_to_date) continue;
          todo.push_back(&photos[i].hypotheses);
          results[i].resize(photos[i].hypotheses.hypotheses.size());
          for (size_t j = 0; j < results[i].size(); ++j) tasks.emplace_back(i, j);
        }
        const BatchObjects objects(db, todo, o.detect);
        Progress progress("detect-warp", tasks.size());
        tbb::parallel_for(size_t{0}, tasks.size(), [&](size_t t) {
          const auto [i, j] = tasks[t];
          const Hypothesis& h = photos[i].hypotheses.hypotheses[j];
          results[i][j] = objects.Detect(photos[i].query, h);
          progress.Step(h.name);
        });
        progress.Done();
        for (size_t i = 0; i < n; ++i) {
          if (!errors[i].empty()) continue;
          try {
            if (!photos[i].up_to_date) WriteWarpFolder(photos[i].dir, results[i]);
            Info("detect-warp: " + o.stems[i] + ":" +
                 (photos[i].up_to_date ? " up to date" : DescribeWarps(results[i])));
          } catch (const std::exception& e) {
            errors[i] = e.what();
          }
        }
        return ReportBatch("detect-warp", errors, "photo(s)");
      });
}
