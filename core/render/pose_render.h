#pragma once
// Pictures for operators: a mesh resting in one of its stable poses on a table.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"
#include "core/stable_poses/stable_poses.h"

namespace afford {

struct PoseRenderOptions {
  int width_px = 640;
  int height_px = 480;
  std::string caption;  // drawn in the top-left corner
  // When set (one per vertex), the mesh is coloured by part label in the paper's palette.
  const std::vector<PartLabel>* part_labels = nullptr;
};

// PNG bytes: the mesh in `pose`, lit from above, on a grey table with a grid of 10 cm squares,
// seen from 35 degrees above the table. INVALID_ARGUMENT for a size outside 64..4096 pixels.
absl::StatusOr<std::string> RenderStablePosePng(const TriangleMesh& mesh, const StablePose& pose,
                                                const PoseRenderOptions& options);

}  // namespace afford
