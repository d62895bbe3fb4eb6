#include "recognition/hypotheses_file.h"

#include <limits>

#include "results/camera_json.h"
#include "util/error.h"
#include "util/json_io.h"

namespace defrecon {
namespace {

int RequireInt(const Json& value, const std::string& where, const std::string& field) {
  if (!value.is_number_integer()) Fail(where, field, "expected an integer, got " + value.dump());
  return static_cast<int>(RequireInteger(value, where, field, std::numeric_limits<int>::min(),
                                         std::numeric_limits<int>::max()));
}

const Json& RequireArray(const Json& value, size_t size, const std::string& where,
                         const std::string& field) {
  if (!value.is_array() || (size && value.size() != size))
    Fail(where, field,
         "expected an array" + (size ? " of " + std::to_string(size) : std::string()) + ", got " +
             value.dump());
  return value;
}

}  // namespace

void WriteHypothesesFile(const std::filesystem::path& path, const HypothesesFile& f) {
  Json hypotheses = Json::array();
  for (const Hypothesis& h : f.hypotheses) {
    Json pairs = Json::array();
    for (const auto& [query, object] : h.word_match_pairs) pairs.push_back({query, object});
    hypotheses.push_back({{"rank", h.rank},
                          {"name", h.name},
                          {"object_id", h.object_id},
                          {"score", h.score},
                          {"word_matches", h.word_matches},
                          {"word_match_pairs", pairs}});
  }
  Json timings = Json::object();
  for (const auto& [stage, ms] : f.timings_ms) timings[stage] = ms;
  const Json j = {{"format_version", kHypothesesFormatVersion},
                  {"image", f.image.string()},
                  {"image_size", {f.image_width, f.image_height}},
                  {"camera", CameraToJson(f.camera)},
                  {"features", f.features},
                  {"num_features", f.num_features},
                  {"hypotheses", hypotheses},
                  {"timings_ms", timings}};
  WriteJsonFile(path, j);
}

HypothesesFile ReadHypothesesFile(const std::filesystem::path& path) {
  const std::string where = path.string();
  const Json j = ReadJsonFile(path);
  if (!j.is_object()) Fail(where, "", "expected a JSON object");
  const int version = RequireInt(RequireField(j, "format_version", where), where, "format_version");
  if (version != kHypothesesFormatVersion)
    Fail(where, "format_version",
         "expected " + std::to_string(kHypothesesFormatVersion) + ", got " +
             std::to_string(version) + " (rerun recognize)");
  HypothesesFile f;
  f.image = RequireString(RequireField(j, "image", where), where, "image");
  const Json& size = RequireArray(RequireField(j, "image_size", where), 2, where, "image_size");
  f.image_width = RequireInt(size[0], where, "image_size[0]");
  f.image_height = RequireInt(size[1], where, "image_size[1]");

  // The camera layout is the one result.json uses (results/camera_json.h).
  f.camera = CameraFromJson(RequireField(j, "camera", where), where, "camera");

  f.features = RequireString(RequireField(j, "features", where), where, "features");
  f.num_features = RequireInt(RequireField(j, "num_features", where), where, "num_features");
  const Json& hs = RequireArray(RequireField(j, "hypotheses", where), 0, where, "hypotheses");
  for (size_t i = 0; i < hs.size(); ++i) {
    const std::string field = "hypotheses[" + std::to_string(i) + "]";
    if (!hs[i].is_object()) Fail(where, field, "expected an object");
    Hypothesis h;
    h.rank = RequireInt(RequireField(hs[i], "rank", where), where, field + ".rank");
    h.name = RequireString(RequireField(hs[i], "name", where), where, field + ".name");
    // The name becomes a file name downstream (warps/<name>.json): never a path.
    if (!IsObjectName(h.name))
      Fail(where, field + ".name", "\"" + h.name + "\" is not an object name ([a-z0-9_-]+)");
    const Json& id = RequireField(hs[i], "object_id", where);
    if (!id.is_number_integer()) Fail(where, field + ".object_id", "expected an integer");
    h.object_id = id.get<int64_t>();
    h.score = RequireNumber(RequireField(hs[i], "score", where), where, field + ".score");
    // Absent in files of earlier versions: unknown.
    h.word_matches = hs[i].contains("word_matches")
                         ? RequireInt(hs[i]["word_matches"], where, field + ".word_matches")
                         : -1;
    if (hs[i].contains("word_match_pairs")) {
      const std::string pf = field + ".word_match_pairs";
      const Json& pairs = RequireArray(hs[i]["word_match_pairs"], 0, where, pf);
      for (size_t k = 0; k < pairs.size(); ++k) {
        const std::string kf = pf + "[" + std::to_string(k) + "]";
        const Json& pair = RequireArray(pairs[k], 2, where, kf);
        const int query = RequireInt(pair[0], where, kf + "[0]");
        const int object = RequireInt(pair[1], where, kf + "[1]");
        if (query < 0 || object < 0) Fail(where, kf, "expected feature indices >= 0");
        h.word_match_pairs.emplace_back(query, object);
      }
    }
    for (const Hypothesis& earlier : f.hypotheses)
      if (earlier.name == h.name)
        Fail(where, field + ".name",
             "\"" + h.name + "\" is hypothesised twice (its warp and mesh would be written twice)");
    f.hypotheses.push_back(h);
  }
  if (j.contains("timings_ms")) {
    const Json& t = j["timings_ms"];
    if (!t.is_object()) Fail(where, "timings_ms", "expected an object");
    for (const auto& [stage, ms] : t.items())
      f.timings_ms[stage] = RequireNumber(ms, where, "timings_ms." + stage);
  }
  return f;
}

std::filesystem::path FeaturesPath(const std::filesystem::path& hypotheses_path,
                                   const HypothesesFile& file) {
  return hypotheses_path.parent_path() / file.features;
}

}  // namespace defrecon
