#pragma once
// Internal to core/recognition: a cluster without a confident answer searched in the probable
// stable poses of the models among its candidates (see PoseSearchOptions).

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "core/recognition/coarse_alignment.h"
#include "core/recognition/frame_context.h"
#include "core/recognition/size_prior.h"

namespace afford::recognition_internal {

// One start of the search: `model` at `start` (its up along the support's normal), lowered
// onto the support, slid over the cluster, and a few coarse planar ICP steps from there; with
// the share of its surface in view that lies on the cluster. None when ICP does not converge
// or too little of the model is in view.
struct SearchStart {
  double overlap = 0;
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
};
std::optional<SearchStart> StartSearchAt(const FrameContext& frame, const ClusterInFrame& cluster,
                                         int model, Eigen::Isometry3d start);

// `best` replaced if a pose found scores higher (and at least PoseSearchOptions::min_score).
// CANCELLED or DEADLINE_EXCEEDED when the budget runs out.
// `sizes` are the frame's (size_prior.h), for the models searched by size.
absl::Status SearchStablePoses(const FrameContext& frame, const PoseSizes& sizes,
                               const ClusterInFrame& cluster,
                               const std::vector<Candidate>& candidates, ObjectHypothesis& best);

}  // namespace afford::recognition_internal
