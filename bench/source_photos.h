#pragma once

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace defrecon {

// The photos Debian ships (opencv-doc's examples, python3-skimage's data) that benchmarks cut
// distractor objects from, in name order. The sample objects' photos (box*, graf*, sudoku)
// are left out, and with `skip_eval_textures` also those sample_data/textures copies: the
// evaluation scenes' objects and backgrounds, so a distractor cut from them would really be in
// the evaluation photos. A missing folder is reported on stdout.
inline std::vector<std::filesystem::path> DebianPhotos(bool skip_eval_textures) {
  namespace fs = std::filesystem;
  std::set<std::string> skipped;
  const fs::path textures = fs::path(DEFRECON_SOURCE_DIR) / "sample_data" / "textures";
  if (skip_eval_textures && fs::is_directory(textures))
    for (const auto& e : fs::directory_iterator(textures)) skipped.insert(e.path().stem().string());
  std::vector<fs::path> photos;
  for (const char* dir :
       {"/usr/share/doc/opencv-doc/examples/data", "/usr/lib/python3/dist-packages/skimage/data"}) {
    if (!fs::is_directory(dir)) {
      std::printf("(missing %s)\n", dir);
      continue;
    }
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string ext = e.path().extension().string(), stem = e.path().stem().string();
      if (stem.rfind("box", 0) == 0 || stem.rfind("graf", 0) == 0 || stem == "sudoku") continue;
      if (skipped.count(stem)) continue;
      if (ext == ".jpg" || ext == ".png") photos.push_back(e.path());
    }
  }
  std::sort(photos.begin(), photos.end());
  return photos;
}

}  // namespace defrecon
