#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "util/json_io.h"

namespace defrecon {

// Options of a scene drawn at random from textures and a seed.
struct RandomSceneOptions {
  uint64_t seed = 1;
  int photos = 10;
  std::vector<std::string> textures;     // one developable object each (sheets of 150-400 mm)
  int distractors = 0;                   // the last this many textures are not in the database
  std::vector<std::string> backgrounds;  // empty: plain grey
  int width = 1280, height = 720;
  double fx = 1300;
  int max_objects = 3;  // per photo, drawn uniformly in 0..max (distractors come on top)
  // Total bend of a sheet drawn uniformly in [0, max_bend_deg]; its long side spans a share of
  // the photo's width drawn in [min_span, max_span] (small: far, few matches).
  double max_bend_deg = 1.2 * 180 / 3.14159265358979323846;  // 1.2 rad
  double min_span = 0.25, max_span = 0.55;
  // This share of the objects is low-texture: their contrast scaled to 0.15-0.35.
  double low_texture_share = 0;
  // The last this many database textures are cushions instead of sheets: non-developable
  // heightfields (a large bump and two small ones, 180-320 mm) ingested from a ring of views,
  // tilted to show their relief. In each photo every bump's height is scaled by a factor
  // drawn in [1 - max_height_change, 1 + max_height_change] and its centre moved by up to
  // 0.2 max_height_change of the size (squashed or puffed over a footprint that stays: the
  // surface stretches a little; 0: the rest shape). Their manifests say so: "deformation":
  // "relief". The sheets, photos and poses otherwise stay what the seed gives without
  // cushions.
  int non_developable = 0;
  double max_height_change = 0.15;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// A scene specification (schemas/scene.schema.json) with random sheet and cushion sizes,
// poses, bends and sensor settings; the same options and seed always give the same spec. Texture
// and background paths are written as given.
Json RandomSceneSpec(const RandomSceneOptions& options);

}  // namespace defrecon
