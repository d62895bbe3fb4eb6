// index-vocab: the database's recognition index (vocabulary tree, visual words of objects).
#include <cstdio>

#include "common/tool_main.h"
#include "recognition/recognition_index.h"
#include "util/error.h"
#include "util/progress.h"

using namespace defrecon;

int main(int argc, char** argv) {
  std::string db_path;
  bool add = false, rebuild = false;
  IndexOptions options;
  return RunTool(
      "index-vocab",
      "Builds the recognition index of an object database: a hierarchical k-means vocabulary "
      "tree over all objects' descriptors and each object's visual words (idf and inverted "
      "files are derived from them when recognize loads the index). --add indexes only the "
      "objects that are new or replaced since, without retraining (and trains when there is no "
      "tree yet); --rebuild retrains. Then writes the index file recognize maps (tree, inverted "
      "files, descriptors by visual word) when it is missing or stale; the database stays the "
      "source of truth, so a lost file is rebuilt from it without quantizing again.",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("--db", db_path, "Object database")->required();
        app.add_option("--index", options.index_file,
                       "Recognition index file to write (default: <db>.rindex)");
        auto* add_flag = app.add_flag("--add", add,
                                      "Index new and replaced objects on the "
                                      "current tree (the default without a flag)");
        app.add_flag("--rebuild", rebuild, "Retrain the tree and reindex every object")
            ->excludes(add_flag);
        app.add_option("--branching", options.tree.branching, "Children per tree node")
            ->check(CLI::Range(2, 256))
            ->capture_default_str();
        app.add_option("--depth", options.tree.depth,
                       "Tree levels (0: leaves about a tenth of the training descriptors)")
            ->check(CLI::Range(0, 12))
            ->capture_default_str();
        app.add_option("--seed", options.tree.seed,
                       "Seed of k-means++ and of the training "
                       "sample")
            ->capture_default_str();
        app.add_option("--iterations", options.tree.iterations, "Lloyd iterations per node")
            ->check(CLI::Range(1, 100))
            ->capture_default_str();
        app.add_option("--max-training", options.max_training,
                       "Train on a random sample of this many descriptors when there are more")
            ->check(CLI::Range(size_t{100}, size_t{100000000}))
            ->capture_default_str();
      },
      [&]() {
        options.rebuild = rebuild;
        Stopwatch clock;
        ObjectDatabase db(db_path, ObjectDatabase::Mode::kReadWrite);
        const IndexReport r = UpdateRecognitionIndex(db, options);
        if (r.trained)
          Info("index-vocab: trained a tree of depth " + std::to_string(r.depth) + ", " +
               std::to_string(r.num_leaves) + " leaves, on " +
               std::to_string(r.training_descriptors) + " of " +
               std::to_string(r.total_descriptors) + " descriptors in " +
               std::to_string(static_cast<int>(r.train_ms)) + " ms");
        Info("index-vocab: " + std::to_string(r.objects_indexed) + " object(s) indexed, " +
             std::to_string(r.stale_removed) + " stale removed, " +
             std::to_string(r.objects_total) + " in the database; " +
             std::to_string(static_cast<int>(clock.Ms())) + " ms");
        Info("index-vocab: " + r.index_file.string() +
             (r.file_written ? ": written, " : ": up to date, ") +
             std::to_string(r.file_bytes >> 20) + " MiB" +
             (r.file_written ? " in " + std::to_string(static_cast<int>(r.file_ms)) + " ms" : "") +
             (r.file_reused_objects ? " (" + std::to_string(r.file_reused_objects) +
                                          " object(s) taken from the previous file)"
                                    : ""));
        return 0;
      });
}
