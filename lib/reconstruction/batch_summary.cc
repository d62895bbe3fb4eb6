#include "reconstruction/batch_summary.h"

#include <algorithm>
#include <map>

#include "objectdb/object_database.h"
#include "results/result_file.h"
#include "util/error.h"

namespace defrecon {

Json SummarizeBatch(const std::filesystem::path& out, const std::vector<std::string>& stems) {
  std::vector<std::string> photos = stems;
  if (photos.empty() && fs::is_directory(out)) {
    for (const auto& entry : fs::directory_iterator(out))
      if (entry.is_directory()) photos.push_back(entry.path().filename().string());
  }
  std::sort(photos.begin(), photos.end());
  std::map<std::string, int> by_name;
  std::map<std::string, double> stage_total;
  Json failed = Json::array(), per_photo = Json::array();
  int accepted = 0, rejected = 0, with_objects = 0, done = 0;
  for (const std::string& stem : photos) {
    try {
      const ImageResult r = ReadResultFolder(out / stem);
      ++done;
      accepted += static_cast<int>(r.objects.size());
      rejected += static_cast<int>(r.rejected.size());
      if (!r.objects.empty()) ++with_objects;
      Json names = Json::array(), timings = Json::object();
      for (const ResultObject& o : r.objects) {
        ++by_name[o.name];
        names.push_back(o.name);
      }
      for (const auto& [stage, ms] : r.timings_ms) {
        stage_total[stage] += ms;
        timings[stage] = ms;
      }
      per_photo.push_back({{"photo", stem},
                           {"objects", names},
                           {"rejected", r.rejected.size()},
                           {"timings_ms", timings}});
    } catch (const Error& e) {
      failed.push_back({{"photo", stem}, {"error", e.what()}});
    }
  }
  Json total = Json::object(), mean = Json::object();
  for (const auto& [stage, ms] : stage_total) {
    total[stage] = ms;
    mean[stage] = done ? ms / done : 0.0;
  }
  return {{"format_version", 1},
          {"out", fs::absolute(out).lexically_normal().string()},
          {"created_at", UtcTimestamp()},
          {"photos", photos.size()},
          {"photos_with_results", done},
          {"photos_with_objects", with_objects},
          {"objects_accepted", accepted},
          {"hypotheses_rejected", rejected},
          {"objects", by_name},
          {"timings_ms", {{"total", total}, {"mean_per_photo", mean}}},
          {"failed", failed},
          {"per_photo", per_photo}};
}

}  // namespace defrecon
