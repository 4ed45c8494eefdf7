#pragma once
// Internal to core/recognition: where a cluster may be one object standing on another
// (StackingOptions says why and how).

#include <optional>
#include <vector>

#include "core/frames/depth_frame.h"
#include "core/recognition/recognition_options.h"
#include "core/recognition/segmentation.h"

namespace afford::recognition_internal {

// The height over `support` at which the cluster `pixels` may be one object standing on
// another: that of its outline's largest step in width (across the camera's view, from the
// 2nd to the 98th percentile), at least `margin_m` from its bottom and its top; none without
// such a step. `distance_scale` widens the smallest step as the depth noise grows
// (FrameContext::DistanceScale).
std::optional<float> StackingHeight(const OrganizedCloud& cloud, const std::vector<int>& pixels,
                                    const TablePlane& support, float distance_scale,
                                    const StackingOptions& options);

}  // namespace afford::recognition_internal
