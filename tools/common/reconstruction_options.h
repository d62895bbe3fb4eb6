#pragma once
// reconstruct's options of the reconstruction itself (ReconstructionOptions): a group of their
// own, so that the tool stays thin.
#include <CLI/CLI.hpp>

#include "reconstruction/object_reconstruction.h"

namespace defrecon {

void AddReconstructionOptions(CLI::App& app, ReconstructionOptions& ro);

}  // namespace defrecon
