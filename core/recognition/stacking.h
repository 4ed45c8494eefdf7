#pragma once
// Internal to core/recognition: where a cluster may be one object standing on another
// (StackingOptions says why and how).

#include <optional>
#include <vector>

#include "core/frames/depth_frame.h"
#include "core/recognition/recognition_options.h"
#include "core/recognition/segmentation.h"
#include "core/recognition/size_prior.h"

namespace afford::recognition_internal {

// The height over `support` at which the cluster `pixels` may be one object standing on
// another: that of its outline's largest step in width (across the camera's view, from the
// 2nd to the 98th percentile), at least `margin_m` from its bottom and its top; none without
// such a step. `distance_scale` widens the smallest step as the depth noise grows
// (FrameContext::DistanceScale).
std::optional<float> StackingHeight(const OrganizedCloud& cloud, const std::vector<int>& pixels,
                                    const TablePlane& support, float distance_scale,
                                    const StackingOptions& options);

// Where the cluster `points`, whose outline shows no step, may be two objects as wide as each
// other, one on the other (StackingOptions::by_size): the height over `support` of a model in
// one of its searched poses, at least `margin_m` from the cluster's bottom and top, at which
// the two parts' footprints' long sides differ by less than a step (`min_step_m` times
// `distance_scale`, `min_step_share`) and both have models of their size (ModelsOfSize, `noise` the
// allowance), the two closest; none when no height gives both.
std::optional<float> StackingHeightBySize(const std::vector<Eigen::Vector3f>& points,
                                          const TablePlane& support, const PoseSizes& sizes,
                                          float distance_scale, double noise,
                                          const StackingOptions& options);

}  // namespace afford::recognition_internal
