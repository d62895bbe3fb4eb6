#include "synthesis/random_scene.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>

#include "results/ground_truth.h"
#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {

void RandomSceneOptions::Check() const {
  if (textures.empty()) Fail("RandomSceneOptions", "textures", "expected at least one texture");
  CheckOption(distractors >= 0 && distractors < static_cast<int>(textures.size()),
              "RandomSceneOptions", "distractors", "fewer distractors than textures", distractors);
  CheckAtLeast("RandomSceneOptions", "photos", photos, 0);
  CheckAtLeast("RandomSceneOptions", "width", width, 1);
  CheckAtLeast("RandomSceneOptions", "height", height, 1);
  CheckPositive("RandomSceneOptions", "fx", fx);
  CheckAtLeast("RandomSceneOptions", "max_objects", max_objects, 0);
  CheckInRange("RandomSceneOptions", "max_bend_deg", max_bend_deg, 0, 270);
  CheckInRange("RandomSceneOptions", "min_span", min_span, 0.01, 1);
  CheckInRange("RandomSceneOptions", "max_span", max_span, min_span, 1);
  CheckInRange("RandomSceneOptions", "low_texture_share", low_texture_share, 0, 1);
  CheckOption(
      non_developable >= 0 && non_developable <= static_cast<int>(textures.size()) - distractors,
      "RandomSceneOptions", "non_developable", "0 to the number of textures in the database",
      non_developable);
  CheckInRange("RandomSceneOptions", "max_height_change", max_height_change, 0, 0.9);
}

namespace {

// Drawn figures kept to 0.1 mm, as a person would write the spec.
double Tenth(double mm) { return std::round(10 * mm) / 10; }

GaussianBump Bump(const Eigen::Vector2d& center, double height, double sigma) {
  GaussianBump b;
  b.center_mm = {Tenth(center.x()), Tenth(center.y())};
  b.height_mm = Tenth(height);
  b.sigma_mm = Tenth(sigma);
  return b;
}

// A cushion's rest heightfield: one large bump near the centre, a small one up and a small
// one down somewhere else; sizes relative to the cushion's.
std::vector<GaussianBump> CushionBumps(const Eigen::Vector2d& size, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0, 1);
  const double w = size.x(), h = size.y();
  std::vector<GaussianBump> bumps;
  bumps.push_back(Bump({w * (0.4 + 0.2 * unit(rng)), h * (0.4 + 0.2 * unit(rng))},
                       w * (0.1 + 0.08 * unit(rng)), w * (0.2 + 0.07 * unit(rng))));
  for (double sign : {1.0, -1.0})
    bumps.push_back(Bump({w * (0.15 + 0.7 * unit(rng)), h * (0.15 + 0.7 * unit(rng))},
                         sign * w * (0.02 + 0.04 * unit(rng)), w * (0.08 + 0.06 * unit(rng))));
  return bumps;
}

// The cushion of this photo: each bump's height scaled, its centre moved (both by nothing at
// max_change 0: the rest shape).
std::vector<GaussianBump> DeformedBumps(const std::vector<GaussianBump>& rest, double size,
                                        double max_change, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1, 1);
  std::vector<GaussianBump> bumps;
  for (const GaussianBump& b : rest)
    bumps.push_back(
        Bump(b.center_mm + 0.2 * max_change * size * Eigen::Vector2d(unit(rng), unit(rng)),
             b.height_mm * (1 + max_change * unit(rng)), b.sigma_mm));
  return bumps;
}

}  // namespace

Json RandomSceneSpec(const RandomSceneOptions& o) {
  o.Check();
  std::mt19937_64 rng(o.seed);
  auto uniform = [&](double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(rng);
  };
  auto index = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  const int in_db = static_cast<int>(o.textures.size()) - o.distractors;
  // Drawn apart, so that a seed's scene without low-texture objects is what it always was.
  std::mt19937_64 texture_rng(o.seed ^ 0x9e3779b97f4a7c15ull);
  std::mt19937_64 cushion_rng(o.seed ^ 0xc2b2ae3d27d4eb4full);  // so are the cushions
  std::uniform_real_distribution<double> unit(0, 1);
  Json objects = Json::array();
  std::vector<double> long_side;
  std::vector<std::vector<GaussianBump>> rest_bumps(o.textures.size());  // cushions' only
  for (size_t i = 0; i < o.textures.size(); ++i) {
    const bool distractor = static_cast<int>(i) >= in_db;
    const double w = uniform(150, 400), aspect = uniform(0.6, 1.0);
    char name[32];
    std::snprintf(name, sizeof(name), "%s%02zu", distractor ? "distractor" : "sheet", i);
    Json obj = {{"name", name},
                {"kind", "developable"},
                {"material", "paper"},
                {"texture", o.textures[i]},
                {"size_mm", {std::round(w), std::round(w * aspect)}}};
    if (distractor) obj["in_database"] = false;
    if (unit(texture_rng) < o.low_texture_share)
      obj["texture_contrast"] = std::round(100 * (0.15 + 0.2 * unit(texture_rng))) / 100;
    if (!distractor && i % 2 == 1)
      obj["sheet_photo"] = {
          {"angled", true},
          {"width", 1024},
          {"height", 768},
          {"rotation_deg", {uniform(-25, 25), uniform(-25, 25), uniform(-10, 10)}}};
    double longest = std::round(w);
    if (!distractor && static_cast<int>(i) >= in_db - o.non_developable) {
      longest = std::round(180 + 140 * unit(cushion_rng));
      const Eigen::Vector2d size(longest, std::round(longest * (0.65 + 0.3 * unit(cushion_rng))));
      std::snprintf(name, sizeof(name), "cushion%02zu", i);
      rest_bumps[i] = CushionBumps(size, cushion_rng);
      obj.erase("sheet_photo");  // (texture_contrast kept)
      obj["name"] = name;
      obj["kind"] = "non-developable";
      obj["material"] = "cloth";
      obj["deformation"] = "relief";  // how DeformedBumps changes them: heights over a footprint
      obj["size_mm"] = {size.x(), size.y()};
      obj["bumps"] = BumpsToJson(rest_bumps[i]);
      obj["views"] = {{"count", 14}, {"elevation_deg", 40}};
    }
    objects.push_back(obj);
    long_side.push_back(longest);
  }
  Json photos = Json::array();
  for (int p = 0; p < o.photos; ++p) {
    char stem[32];
    std::snprintf(stem, sizeof(stem), "r%03d", p);
    Json photo = {{"stem", stem}, {"width", o.width}, {"height", o.height}, {"fx", o.fx}};
    if (!o.backgrounds.empty())
      photo["background"] = o.backgrounds[index(static_cast<int>(o.backgrounds.size()))];
    photo["noise_sigma"] = uniform(1, 5);
    photo["gain"] = uniform(0.8, 1.2);
    photo["bias"] = uniform(-15, 15);
    photo["jpeg_quality"] = static_cast<int>(uniform(75, 95));
    photo["ambient"] = uniform(0.4, 0.8);
    photo["light_direction"] = {uniform(-0.5, 0.5), uniform(-0.5, 0.5), 1.0};
    // Distinct objects: a shuffled prefix of the database ones, plus maybe one distractor.
    std::vector<int> order(in_db);
    for (int i = 0; i < in_db; ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<int> chosen(order.begin(),
                            order.begin() + std::min(in_db, index(o.max_objects + 1)));
    if (o.distractors > 0 && uniform(0, 1) < 0.4) chosen.push_back(in_db + index(o.distractors));
    Json instances = Json::array();
    for (int k : chosen) {
      // Depth such that the object's long side spans its share of the image width.
      const double span = uniform(o.min_span, o.max_span) * o.width;
      const double depth = o.fx * long_side[k] / span;
      const double margin = 0.5 * span;
      const double total =
          uniform(0, o.max_bend_deg * 3.14159265358979323846 / 180);  // total bend, radians
      const double c0 = total / long_side[k] * (index(2) ? 1 : -1);
      instances.push_back({{"object", objects[k]["name"]},
                           {"center_px",
                            {std::round(uniform(std::min(margin, 0.5 * o.width),
                                                std::max(o.width - margin, 0.5 * o.width))),
                             std::round(uniform(std::min(margin, 0.5 * o.height),
                                                std::max(o.height - margin, 0.5 * o.height)))}},
                           {"depth_mm", std::round(depth)},
                           {"rotation_deg", {uniform(-30, 30), uniform(-30, 30), uniform(-45, 45)}},
                           {"bend",
                            {{"direction_deg", std::round(uniform(-90, 90))},
                             {"curvature_per_mm", {c0, uniform(-0.5, 0.5) * std::abs(c0)}}}}});
      if (!rest_bumps[k].empty()) {
        Json& cushion = instances.back();
        cushion.erase("bend");
        cushion["bumps"] = BumpsToJson(
            DeformedBumps(rest_bumps[k], long_side[k], o.max_height_change, cushion_rng));
      }
    }
    photo["instances"] = instances;
    photos.push_back(photo);
  }
  return {{"seed", o.seed},
          {"notes", "drawn at random by synth-scene --random-spec"},
          {"objects", objects},
          {"photos", photos}};
}

}  // namespace defrecon
