#include "reconstruction/batch_summary.h"

#include <algorithm>
#include <limits>

#include "model/object_model.h"
#include "results/result_file.h"
#include "util/error.h"

namespace defrecon {

namespace {

int RequireCount(const Json& j, const std::string& key, const std::string& where) {
  return static_cast<int>(
      RequireInteger(RequireField(j, key, where), where, key, 0, std::numeric_limits<int>::max()));
}

std::map<std::string, double> RequireTimings(const Json& j, const std::string& key,
                                             const std::string& where) {
  const Json& t = RequireField(j, key, where);
  if (!t.is_object()) Fail(where, key, "expected an object {stage: ms}");
  std::map<std::string, double> out;
  for (auto it = t.begin(); it != t.end(); ++it)
    out[it.key()] = RequireNumber(it.value(), where, key + "." + it.key());
  return out;
}

const Json& RequireArray(const Json& j, const std::string& key, const std::string& where) {
  const Json& a = RequireField(j, key, where);
  if (!a.is_array()) Fail(where, key, "expected an array");
  return a;
}

}  // namespace

BatchSummary SummarizeBatch(const fs::path& out, const std::vector<std::string>& stems) {
  std::vector<std::string> photos = stems;
  if (photos.empty() && fs::is_directory(out)) {
    for (const auto& entry : fs::directory_iterator(out))
      if (entry.is_directory()) photos.push_back(entry.path().filename().string());
  }
  std::sort(photos.begin(), photos.end());
  BatchSummary s;
  s.out = fs::absolute(out).lexically_normal().string();
  s.created_at = UtcTimestamp();
  s.photos = photos.size();
  for (const std::string& stem : photos) {
    try {
      const ImageResult r = ReadResultFolder(out / stem);
      ++s.photos_with_results;
      s.objects_accepted += static_cast<int>(r.objects.size());
      s.hypotheses_rejected += static_cast<int>(r.rejected.size());
      if (!r.objects.empty()) ++s.photos_with_objects;
      BatchSummary::Photo p;
      p.photo = stem;
      p.rejected = r.rejected.size();
      for (const ResultObject& o : r.objects) {
        ++s.objects[o.name];
        p.objects.push_back(o.name);
      }
      for (const auto& [stage, ms] : r.timings_ms) {
        s.total_ms[stage] += ms;
        p.timings_ms[stage] = ms;
      }
      s.per_photo.push_back(std::move(p));
    } catch (const Error& e) {
      s.failed.push_back({stem, e.what()});
    }
  }
  for (const auto& [stage, ms] : s.total_ms)
    s.mean_per_photo_ms[stage] = s.photos_with_results ? ms / s.photos_with_results : 0.0;
  return s;
}

std::vector<std::string> SummaryLines(const BatchSummary& summary) {
  std::vector<std::string> lines;
  for (const BatchSummary::Photo& photo : summary.per_photo) {
    std::string names;
    for (const std::string& n : photo.objects) names += " " + n;
    lines.push_back(photo.photo + ":" + (names.empty() ? " no object" : names));
  }
  lines.push_back((std::filesystem::path(summary.out) / kSummaryFile).string() + ": " +
                  std::to_string(summary.photos) + " photo(s), " +
                  std::to_string(summary.objects_accepted) + " object(s), " +
                  std::to_string(summary.failed.size()) + " failed");
  return lines;
}

Json SummaryToJson(const BatchSummary& s) {
  Json failed = Json::array(), per_photo = Json::array();
  for (const BatchSummary::Failure& f : s.failed)
    failed.push_back({{"photo", f.photo}, {"error", f.error}});
  for (const BatchSummary::Photo& p : s.per_photo)
    per_photo.push_back({{"photo", p.photo},
                         {"objects", p.objects},
                         {"rejected", p.rejected},
                         {"timings_ms", p.timings_ms}});
  return {{"format_version", 1},
          {"out", s.out},
          {"created_at", s.created_at},
          {"photos", s.photos},
          {"photos_with_results", s.photos_with_results},
          {"photos_with_objects", s.photos_with_objects},
          {"objects_accepted", s.objects_accepted},
          {"hypotheses_rejected", s.hypotheses_rejected},
          {"objects", s.objects},
          {"timings_ms", {{"total", s.total_ms}, {"mean_per_photo", s.mean_per_photo_ms}}},
          {"failed", failed},
          {"per_photo", per_photo}};
}

BatchSummary SummaryFromJson(const Json& j, const std::string& where) {
  if (!j.is_object()) Fail(where, "", "expected a JSON object");
  if (RequireField(j, "format_version", where) != 1)
    Fail(where, "format_version", "expected 1 (written by another version of reconstruct)");
  BatchSummary s;
  s.out = RequireString(RequireField(j, "out", where), where, "out");
  s.created_at = RequireString(RequireField(j, "created_at", where), where, "created_at");
  s.photos = static_cast<size_t>(RequireCount(j, "photos", where));
  s.photos_with_results = RequireCount(j, "photos_with_results", where);
  s.photos_with_objects = RequireCount(j, "photos_with_objects", where);
  s.objects_accepted = RequireCount(j, "objects_accepted", where);
  s.hypotheses_rejected = RequireCount(j, "hypotheses_rejected", where);
  const Json& objects = RequireField(j, "objects", where);
  if (!objects.is_object()) Fail(where, "objects", "expected an object {name: count}");
  for (auto it = objects.begin(); it != objects.end(); ++it)
    s.objects[it.key()] = RequireCount(objects, it.key(), where + ": objects");
  const Json& timings = RequireField(j, "timings_ms", where);
  s.total_ms = RequireTimings(timings, "total", where + ": timings_ms");
  s.mean_per_photo_ms = RequireTimings(timings, "mean_per_photo", where + ": timings_ms");
  for (const Json& f : RequireArray(j, "failed", where)) {
    const std::string w = where + ": failed[]";
    s.failed.push_back({RequireString(RequireField(f, "photo", w), w, "photo"),
                        RequireString(RequireField(f, "error", w), w, "error")});
  }
  for (const Json& pj : RequireArray(j, "per_photo", where)) {
    const std::string w = where + ": per_photo[]";
    BatchSummary::Photo p;
    p.photo = RequireString(RequireField(pj, "photo", w), w, "photo");
    for (const Json& name : RequireArray(pj, "objects", w))
      p.objects.push_back(RequireString(name, w, "objects[]"));
    p.rejected = static_cast<size_t>(RequireCount(pj, "rejected", w));
    p.timings_ms = RequireTimings(pj, "timings_ms", w);
    s.per_photo.push_back(std::move(p));
  }
  return s;
}

void WriteBatchSummary(const fs::path& out, const BatchSummary& summary) {
  WriteJsonFile(out / kSummaryFile, SummaryToJson(summary));
}

BatchSummary ReadBatchSummary(const fs::path& out) {
  const fs::path file = out / kSummaryFile;
  return SummaryFromJson(ReadJsonFile(file), file.string());
}

}  // namespace defrecon
