// evaluate: results OUT/<stem>/ against ground truth GT/<stem>/ (from synth-scene):
// detection precision and recall, per object RMSE and median error over the visible part
// (also after the best scale), the rigid pose's errors, per-stage timings.
#include <cstdio>

#include "common/tool_main.h"
#include "results/evaluation.h"

using namespace defrecon;

int main(int argc, char** argv) {
  std::string out, gt, json_file;
  bool json = false;
  return RunTool(
      "evaluate",
      "Compares the results OUT/<stem>/result.json (+ meshes) with the ground truth "
      "GT/<stem>/ written by synth-scene: detection precision and recall, and per accepted "
      "object the RMSE and median distance of the reconstructed vertices to the true surface "
      "over the visible part, in mm and % of the template diagonal; the same after the best "
      "scaling of the reconstruction about the camera centre (scaled_%, with that scale s*); "
      "the error of the centroid in % of its distance and the rotation of the best rigid fit "
      "onto the true points (centroid_%, rot_deg); per-stage timings.",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("out", out, "Results folder OUT")->required()->check(CLI::ExistingDirectory);
        app.add_option("gt", gt, "Ground-truth folder GT")
            ->required()
            ->check(CLI::ExistingDirectory);
        app.add_flag("--json", json, "Print JSON instead of the table");
        app.add_option("--write-json", json_file, "Also write the JSON report to this file");
      },
      [&]() {
        const Evaluation e = EvaluateFolders(out, gt);
        const Json j = EvaluationToJson(e);
        if (!json_file.empty()) WriteJsonFile(json_file, j);
        if (json)
          std::printf("%s\n", j.dump(2).c_str());
        else
          std::printf("%s", EvaluationTable(e).c_str());
        return 0;
      });
}
