#pragma once
// Internal to core/recognition: a cluster without a confident answer searched in the probable
// stable poses of the models among its candidates (see PoseSearchOptions).

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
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

// One model a cluster is searched in, and the poses tried (indices into its stable poses).
struct SearchedModel {
  int model = -1;
  std::vector<size_t> poses;
};
// The models an unconfident cluster is searched in, in the order their finds are taken: the
// first PoseSearchOptions::models of its candidates' models in their probable poses, then the
// models of its size (`sizes`, the frame's) in the poses that give it.
std::vector<SearchedModel> ModelsToSearch(const FrameContext& frame, const PoseSizes& sizes,
                                          const ClusterInFrame& cluster,
                                          const std::vector<Candidate>& candidates);
// One model searched: its best starts refined and verified, in the order they are taken.
// Each model's search is independent of the others', so they may run on any threads.
// CANCELLED or DEADLINE_EXCEEDED when the budget runs out.
absl::StatusOr<std::vector<Refined>> SearchModel(const FrameContext& frame,
                                                 const ClusterInFrame& cluster,
                                                 const SearchedModel& searched);
// `best` replaced by each find of `model`, in order, that scores higher than it and at least
// PoseSearchOptions::min_score.
void TakeSearchFinds(const FrameContext& frame, int model, const std::vector<Refined>& finds,
                     ObjectHypothesis& best);

}  // namespace afford::recognition_internal
