#pragma once

#include <vector>

#include "geometry/mesh.h"
#include "meshing/rigid_alignment.h"
#include "results/surface.h"

namespace defrecon {

// How close a template T is to the true surface it was built from: T is rigidly aligned to
// the surface (ICP on a 2 mm sampling; T's scale is its own, from extent_mm), then each
// vertex's exact distance to the surface is taken.
struct TemplateAccuracy {
  double rmse_mm = 0;
  double max_mm = 0;
  RigidAlignment alignment;  // T -> the surface's local frame
};
TemplateAccuracy MeasureTemplateAccuracy(const TriMesh& mesh, const SurfaceModel& truth);

}  // namespace defrecon
