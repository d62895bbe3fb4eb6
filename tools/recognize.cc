// recognize: photos -> OUT/<stem>/{features.feat, hypotheses.json} (objects ranked by word
// matches, then tf-idf).
#include <tbb/parallel_for.h>

#include <cstdio>

#include "common/tool_main.h"
#include "recognition/photo_recognizer.h"
#include "util/error.h"
#include "util/progress.h"

using namespace defrecon;

int main(int argc, char** argv) {
  std::string db_path, out = "out", camera, index_file;
  std::vector<std::string> inputs;
  RecognizeOptions options;
  SiftCliOptions sift;
  bool force = false;
  return RunTool(
      "recognize",
      "Finds which database objects each photo may show: extracts its features (kept in "
      "OUT/<stem>/features.feat for detect-warp), quantizes them through the vocabulary tree, "
      "scores the objects with the L1 tf-idf score and ranks them by their matches inside visual "
      "words (then that score) into OUT/<stem>/hypotheses.json. Photos are "
      "processed in parallel; a photo that fails does not stop the others.",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("--db", db_path, "Object database with a recognition index (index-vocab)")
            ->required();
        app.add_option("--index", index_file,
                       "Recognition index file written by index-vocab (default: <db>.rindex)");
        app.add_option("images", inputs, "Photos, or folders of photos")->required();
        app.add_option("-o,--out", out, "Output folder receiving <stem>/")->capture_default_str();
        app.add_option("--camera", camera,
                       "Calibration file for every photo (default: <stem>.camera.yml, then "
                       "camera.yml beside the photo)")
            ->check(CLI::ExistingFile);
        app.add_option("--max-hypotheses", options.rank.max_hypotheses,
                       "At most this many objects per photo (M1)")
            ->check(CLI::Range(1, 1000))
            ->capture_default_str();
        app.add_option("--min-relative-score", options.rank.min_relative_score,
                       "Drop objects without word matches scoring below this fraction of the best "
                       "one")
            ->check(CLI::Range(0.0, 1.0))
            ->capture_default_str();
        app.add_option("--word-match-ratio", options.rank.word_match_ratio,
                       "Lowe's ratio for the matches inside visual words")
            ->check(CLI::Range(0.1, 1.0))
            ->capture_default_str();
        app.add_flag("-f,--force", force,
                     "Redo photos whose hypotheses are newer than the photo, its camera files, "
                     "the database and the index");
        AddSiftOptions(app, sift);
      },
      [&]() {
        options.sift.max_features = sift.max_features;
        options.sift.max_image_size = sift.max_image_size;
        options.camera = camera;
        options.Check();
        const std::vector<fs::path> images = CollectImages(inputs);
        const ObjectDatabase db(db_path, ObjectDatabase::Mode::kReadOnly);
        const Stopwatch open_clock;
        const RecognitionIndex index = LoadRecognitionIndex(db, index_file);
        char opened[160];
        std::snprintf(opened, sizeof(opened),
                      "recognize: index of %zu objects, %zu descriptors opened in %.1f ms",
                      index.objects.size(), index.matcher.num_descriptors(), open_clock.Ms());
        Info(opened);
        const fs::path index_path = IndexPath(db_path, index_file);
        if (index.unindexed)
          Warn("recognize: " + std::to_string(index.unindexed) +
               " object(s) of the database are not indexed; run 'index-vocab --db " + db_path +
               " --add'");
        Progress progress("recognize", images.size());
        std::vector<std::string> errors(images.size());
        tbb::parallel_for(size_t{0}, images.size(), [&](size_t i) {
          const fs::path dir = fs::path(out) / ImageStem(images[i]);
          try {
            if (!force &&
                RecognitionUpToDate(dir, images[i], options.camera, {db_path, index_path})) {
              Info("recognize: " + images[i].string() + ": up to date");
              progress.Step();
              return;
            }
            const PhotoRecognition r = RecognizePhoto(index, images[i], options);
            for (const std::string& w : r.warnings) Warn("recognize: " + w);
            WritePhotoRecognition(dir, r);
            std::string best = r.hypotheses.hypotheses.empty()
                                   ? "no hypothesis"
                                   : "best " + r.hypotheses.hypotheses[0].name + " (" +
                                         std::to_string(r.hypotheses.hypotheses[0].word_matches) +
                                         " word matches)";
            Info("recognize: " + images[i].string() + ": " +
                 std::to_string(r.hypotheses.num_features) + " features, " + best);
          } catch (const std::exception& e) {
            errors[i] = e.what();
            // Results of an earlier version of the photo must not pass for this one's: without
            // hypotheses the later steps fail for it too.
            std::error_code ignored;
            for (const char* stale : {"hypotheses.json", "result.json"})
              fs::remove(dir / stale, ignored);
          }
          progress.Step();
        });
        progress.Done();
        return ReportBatch("recognize", errors, "photo(s)");
      });
}
