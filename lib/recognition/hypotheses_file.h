#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "geometry/camera.h"

namespace defrecon {

// OUT/<stem>/hypotheses.json, written by recognize and read by detect-warp
// (schemas/hypotheses.schema.json). The one place that reads or writes it.
inline constexpr int kHypothesesFormatVersion = 1;

struct Hypothesis {
  int rank = 0;  // 1 = best
  std::string name;
  int64_t object_id = 0;
  double score = 0;      // similarity 1 - ||q - d||_1 / 2, in [0, 1], higher is better
  int word_matches = 0;  // photo descriptors matched to it inside their visual words (-1: unknown)
  // Those matches as (photo feature, template feature) pairs, by photo feature: the first
  // correspondences detect-warp verifies (empty in files of earlier recognize versions).
  std::vector<std::pair<int, int>> word_match_pairs;
};

struct HypothesesFile {
  std::filesystem::path image;  // absolute
  int image_width = 0, image_height = 0;
  Camera camera;                           // camera.yml or DefaultCamera; source "default" or file
  std::string features = "features.feat";  // relative to the hypotheses file's folder
  int num_features = 0;
  std::vector<Hypothesis> hypotheses;        // by rank
  std::map<std::string, double> timings_ms;  // features, quantize, score, word_matches
};

void WriteHypothesesFile(const std::filesystem::path& path, const HypothesesFile& file);
// Validates every field; errors name the file and the field.
HypothesesFile ReadHypothesesFile(const std::filesystem::path& path);
// The features file a hypotheses file refers to.
std::filesystem::path FeaturesPath(const std::filesystem::path& hypotheses_path,
                                   const HypothesesFile& file);

}  // namespace defrecon
