#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "util/json_io.h"

namespace defrecon {

// OUT/summary.json of a batch (schemas/summary.schema.json): counts of photos, accepted and
// rejected objects, objects by name, timings per stage (total and mean per photo), and the
// photos without a readable result ("failed"). `stems` lists the photos of the batch; empty
// means every sub-folder of `out`.
Json SummarizeBatch(const std::filesystem::path& out, const std::vector<std::string>& stems);

}  // namespace defrecon
