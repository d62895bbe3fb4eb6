#include <gtest/gtest.h>

#include "option_checks.h"
#include "recognition/photo_recognizer.h"
#include "recognition/recognition_index.h"
#include "recognition/vocab_tree.h"

namespace defrecon {
namespace {

using testing::ExpectRefused;

TEST(VocabTreeParams, CheckRefusesValuesOutOfRange) {
  ExpectRefused<VocabTreeParams>("branching", [](VocabTreeParams& o) { o.branching = 1; });
  ExpectRefused<VocabTreeParams>("depth", [](VocabTreeParams& o) { o.depth = -1; });
  ExpectRefused<VocabTreeParams>("iterations", [](VocabTreeParams& o) { o.iterations = 0; });
  ExpectRefused<IndexOptions>("max_training", [](IndexOptions& o) { o.max_training = 0; });
  ExpectRefused<IndexOptions>("branching", [](IndexOptions& o) { o.tree.branching = 0; });
  VocabTreeParams bad;
  bad.iterations = 0;
  EXPECT_THROW(VocabTree::Train(Descriptors::Zero(20, kDescriptorDim), bad), Error);
}

TEST(RankOptions, CheckRefusesValuesOutOfRange) {
  ExpectRefused<RankOptions>("max_hypotheses", [](RankOptions& o) { o.max_hypotheses = 0; });
  ExpectRefused<RankOptions>("min_relative_score",
                             [](RankOptions& o) { o.min_relative_score = 1.5; });
  ExpectRefused<RankOptions>("word_match_ratio", [](RankOptions& o) { o.word_match_ratio = 0; });
  ExpectRefused<RecognizeOptions>("word_match_ratio",
                                  [](RecognizeOptions& o) { o.rank.word_match_ratio = 2; });
  ExpectRefused<RecognizeOptions>("max_features",
                                  [](RecognizeOptions& o) { o.sift.max_features = -1; });
  RankOptions bad;
  bad.max_hypotheses = 0;
  EXPECT_THROW(RankObjects(RecognitionIndex(), {}, bad), Error);
}

}  // namespace
}  // namespace defrecon
