#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "features/features.h"
#include "features/sift_extractor.h"
#include "recognition/hypotheses_file.h"
#include "recognition/recognition_index.h"

namespace defrecon {

// Image files given as files or folders (a folder's images in name order, not recursive).
// Fails naming an argument that is neither, and two images that would share OUT/<stem>/.
std::vector<std::filesystem::path> CollectImages(const std::vector<std::string>& arguments);
bool HasImageExtension(const std::filesystem::path& path);

struct RecognizeOptions {
  SiftOptions sift;
  RankOptions rank;
  std::filesystem::path camera;  // --camera override; empty: camera.yml beside the photo
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

struct PhotoRecognition {
  HypothesesFile hypotheses;
  Features features;  // as extracted: original, distorted pixels
  bool default_camera = false;
  std::vector<std::string> warnings;
};

// Features, camera, quantization and scores of one photo. Fails (defrecon::Error naming the
// photo) when it cannot be read; a photo without features gets no hypotheses and a warning.
PhotoRecognition RecognizePhoto(const RecognitionIndex& index, const std::filesystem::path& image,
                                const RecognizeOptions& options);

// OUT/<stem>/hypotheses.json is newer than the photo, the camera files that apply to it and
// every one of `inputs` (the database, the index file): recognizing it again would change
// nothing.
bool RecognitionUpToDate(const std::filesystem::path& out_dir, const std::filesystem::path& image,
                         const std::filesystem::path& camera_override,
                         const std::vector<std::filesystem::path>& inputs);

// OUT/<stem>/features.feat and hypotheses.json, swapped in as a whole.
void WritePhotoRecognition(const std::filesystem::path& out_dir, const PhotoRecognition& result);

}  // namespace defrecon
