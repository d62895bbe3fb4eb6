#include "results/result_file.h"

#include <algorithm>
#include <limits>

#include "geometry/mesh_io.h"
#include "results/camera_json.h"
#include "util/error.h"

namespace defrecon {

namespace {

const char* const kObjectKeys[] = {
    "name", "kind", "score", "matches", "inliers", "mesh", "reprojection_rms_px"};

Json Extra(const Json& j, const std::vector<std::string>& known) {
  Json extra = Json::object();
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(known.begin(), known.end(), it.key()) == known.end())
      extra[it.key()] = it.value();
  return extra;
}

int RequireCount(const Json& j, const std::string& where, const std::string& field) {
  const double v = RequireNumber(j, where, field);
  // Up to int's range, so that it converts (RequireNumber allows up to 1e12).
  if (v < 0 || v > std::numeric_limits<int>::max() ||
      v != static_cast<double>(static_cast<long long>(v)))
    Fail(where, field, "expected a count (integer >= 0), got " + j.dump());
  return static_cast<int>(v);
}

}  // namespace

const ResultObject* ImageResult::Find(const std::string& name) const {
  for (const ResultObject& o : objects)
    if (o.name == name) return &o;
  return nullptr;
}

Json ResultToJson(const ImageResult& r) {
  Json objects = Json::array();
  for (const ResultObject& o : r.objects) {
    Json j = o.extra.is_object() ? o.extra : Json::object();
    j["name"] = o.name;
    j["kind"] = o.kind;
    j["score"] = o.score;
    j["matches"] = o.matches;
    j["inliers"] = o.inliers;
    j["mesh"] = o.mesh;
    j["reprojection_rms_px"] = o.reprojection_rms_px;
    objects.push_back(j);
  }
  Json rejected = Json::array();
  for (const RejectedHypothesis& h : r.rejected) {
    Json j = h.extra.is_object() ? h.extra : Json::object();
    j["name"] = h.name;
    j["reason"] = h.reason;
    rejected.push_back(j);
  }
  Json timings = Json::object();
  for (const auto& [stage, ms] : r.timings_ms) timings[stage] = ms;
  Json out = {{"image", r.image},
              {"camera", CameraToJson(r.camera)},
              {"objects", objects},
              {"rejected", rejected},
              {"timings_ms", timings}};
  if (r.focal_estimate)
    out["focal_estimate"] = {{"default_px", r.focal_estimate->default_px},
                             {"sampled_px", r.focal_estimate->sampled_px},
                             {"spread_factor", r.focal_estimate->spread_factor},
                             {"refined_px", r.focal_estimate->refined_px}};
  if (r.focal_estimate && r.focal_estimate->profile_px > 0)
    out["focal_estimate"].update({{"profile_px", r.focal_estimate->profile_px},
                                  {"profile_steps", r.focal_estimate->profile_steps}});
  if (r.focal_estimate && r.focal_estimate->sigma_factor > 0)
    out["focal_estimate"]["sigma_factor"] = r.focal_estimate->sigma_factor;
  return out;
}

ImageResult ResultFromJson(const Json& j, const std::string& where) {
  if (!j.is_object()) Fail(where, "", "expected a JSON object");
  ImageResult r;
  r.image = RequireString(RequireField(j, "image", where), where, "image");
  r.camera = CameraFromJson(RequireField(j, "camera", where), where, "camera");
  const Json& objects = RequireField(j, "objects", where);
  if (!objects.is_array()) Fail(where, "objects", "expected an array");
  const std::vector<std::string> object_keys(std::begin(kObjectKeys), std::end(kObjectKeys));
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::string f = "objects[" + std::to_string(i) + "]";
    const Json& oj = objects[i];
    if (!oj.is_object()) Fail(where, f, "expected an object");
    const std::string w = where + ": " + f;
    ResultObject o;
    o.name = RequireObjectName(RequireField(oj, "name", w), where, f + ".name");
    if (r.Find(o.name)) Fail(where, f + ".name", "object \"" + o.name + "\" listed twice");
    o.kind = RequireString(RequireField(oj, "kind", w), where, f + ".kind");
    if (o.kind != "developable" && o.kind != "non-developable")
      Fail(where, f + ".kind", "expected \"developable\" or \"non-developable\"");
    o.score = RequireNumber(RequireField(oj, "score", w), where, f + ".score");
    o.matches = RequireCount(RequireField(oj, "matches", w), where, f + ".matches");
    o.inliers = RequireCount(RequireField(oj, "inliers", w), where, f + ".inliers");
    if (o.inliers > o.matches) Fail(where, f + ".inliers", "expected at most matches");
    o.mesh = RequireString(RequireField(oj, "mesh", w), where, f + ".mesh");
    if (o.mesh.empty() || o.mesh.find('/') != std::string::npos || o.mesh.find("..") == 0)
      Fail(where, f + ".mesh", "expected a file name in the result folder");
    o.reprojection_rms_px = RequireNumber(RequireField(oj, "reprojection_rms_px", w), where,
                                          f + ".reprojection_rms_px");
    if (o.reprojection_rms_px < 0) Fail(where, f + ".reprojection_rms_px", "expected >= 0");
    o.extra = Extra(oj, object_keys);
    r.objects.push_back(std::move(o));
  }
  const Json& rejected = RequireField(j, "rejected", where);
  if (!rejected.is_array()) Fail(where, "rejected", "expected an array");
  for (size_t i = 0; i < rejected.size(); ++i) {
    const std::string f = "rejected[" + std::to_string(i) + "]";
    const Json& hj = rejected[i];
    if (!hj.is_object()) Fail(where, f, "expected an object");
    RejectedHypothesis h;
    h.name = RequireObjectName(RequireField(hj, "name", where + ": " + f), where, f + ".name");
    h.reason = RequireString(RequireField(hj, "reason", where + ": " + f), where, f + ".reason");
    h.extra = Extra(hj, {"name", "reason"});
    r.rejected.push_back(std::move(h));
  }
  if (j.contains("focal_estimate")) {
    const Json& f = j["focal_estimate"];
    if (!f.is_object()) Fail(where, "focal_estimate", "expected an object");
    const auto px = [&](const char* key) {
      const double v = RequireNumber(RequireField(f, key, where + ": focal_estimate"), where,
                                     std::string("focal_estimate.") + key);
      if (!(v > 0)) Fail(where, std::string("focal_estimate.") + key, "expected > 0");
      return v;
    };
    r.focal_estimate =
        FocalEstimate{px("default_px"), px("sampled_px"), px("spread_factor"), px("refined_px")};
    if (f.contains("profile_px")) {
      r.focal_estimate->profile_px = px("profile_px");
      r.focal_estimate->profile_steps =
          RequireCount(RequireField(f, "profile_steps", where + ": focal_estimate"), where,
                       "focal_estimate.profile_steps");
    }
    if (f.contains("sigma_factor")) {
      r.focal_estimate->sigma_factor = px("sigma_factor");
      if (r.focal_estimate->sigma_factor < 1)
        Fail(where, "focal_estimate.sigma_factor", "expected a factor of at least 1");
    }
  }
  const Json& timings = RequireField(j, "timings_ms", where);
  if (!timings.is_object()) Fail(where, "timings_ms", "expected an object {stage: ms}");
  for (auto it = timings.begin(); it != timings.end(); ++it) {
    const double ms = RequireNumber(it.value(), where, "timings_ms." + it.key());
    if (ms < 0) Fail(where, "timings_ms." + it.key(), "expected >= 0 ms");
    r.timings_ms.emplace_back(it.key(), ms);
  }
  return r;
}

void WriteResultFolder(const fs::path& dir, const ImageResult& result,
                       const std::map<std::string, TriMesh>& meshes,
                       const std::function<void(const fs::path&)>& extra_files) {
  for (const ResultObject& o : result.objects)
    if (!meshes.count(o.name)) Fail(dir.string(), o.name, "accepted object without a mesh");
  ResultFromJson(ResultToJson(result), (dir / kResultFile).string());  // validates
  // OUT/<stem>/ also holds the earlier steps' files (features, hypotheses, warps), so the
  // folder is not swapped whole: each file is written atomically and result.json last, its
  // presence meaning the rest is complete. A previous result is withdrawn first.
  fs::create_directories(dir);
  std::vector<std::string> stale;
  if (fs::exists(dir / kResultFile)) {
    try {
      for (const ResultObject& o : ReadResultFolder(dir).objects) stale.push_back(o.mesh);
    } catch (const Error&) {
      // An unreadable old result names nothing we could clean up.
    }
    fs::remove(dir / kResultFile);
  }
  for (const ResultObject& o : result.objects) WritePly(dir / o.mesh, meshes.at(o.name));
  if (extra_files) extra_files(dir);
  for (const std::string& mesh : stale) {
    const bool still_used = std::any_of(result.objects.begin(), result.objects.end(),
                                        [&](const ResultObject& o) { return o.mesh == mesh; });
    std::error_code ignored;
    if (!still_used) fs::remove(dir / mesh, ignored);
  }
  WriteJsonFile(dir / kResultFile, ResultToJson(result));
}

ImageResult ReadResultFolder(const fs::path& dir) {
  const fs::path file = dir / kResultFile;
  if (!fs::exists(file)) Fail(file.string(), "", "no such file (expected a result folder)");
  ImageResult r = ResultFromJson(ReadJsonFile(file), file.string());
  for (size_t i = 0; i < r.objects.size(); ++i)
    if (!fs::exists(dir / r.objects[i].mesh))
      Fail(file.string(), "objects[" + std::to_string(i) + "].mesh",
           "no such file: " + (dir / r.objects[i].mesh).string());
  return r;
}

TriMesh ReadResultMesh(const fs::path& dir, const ResultObject& object) {
  return ReadPly(dir / object.mesh);
}

}  // namespace defrecon
