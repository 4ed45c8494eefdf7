#pragma once
// Internal to core/recognition: the best hypothesis of a cluster set down in its model's stable
// poses on the support (see SetDownOptions).

#include <Eigen/Geometry>
#include <cstddef>

#include "absl/status/status.h"
#include "core/recognition/frame_context.h"

namespace afford::recognition_internal {

// `best` (its model's view `best_view` moved by `best_camera_from_view`) replaced by a set-down
// pose that fits as well. CANCELLED or DEADLINE_EXCEEDED when the budget runs out.
absl::Status SetDown(const FrameContext& frame, const ClusterInFrame& cluster, size_t best_view,
                     const Eigen::Isometry3f& best_camera_from_view, ObjectHypothesis& best);

}  // namespace afford::recognition_internal
