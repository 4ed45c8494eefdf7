#pragma once
// Internal to core/recognition: a cluster without a confident answer searched in the probable
// stable poses of the models among its candidates (see PoseSearchOptions).

#include <vector>

#include "absl/status/status.h"
#include "core/recognition/coarse_alignment.h"
#include "core/recognition/frame_context.h"
#include "core/recognition/size_prior.h"

namespace afford::recognition_internal {

// `best` replaced if a pose found scores higher (and at least PoseSearchOptions::min_score).
// CANCELLED or DEADLINE_EXCEEDED when the budget runs out.
// `sizes` are the frame's (size_prior.h), for the models searched by size.
absl::Status SearchStablePoses(const FrameContext& frame, const PoseSizes& sizes,
                               const ClusterInFrame& cluster,
                               const std::vector<Candidate>& candidates, ObjectHypothesis& best);

}  // namespace afford::recognition_internal
