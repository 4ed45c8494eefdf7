#pragma once
// Internal to core/recognition: which models could be the object a cluster shows, by size. An
// object resting on its support in a stable pose stands as high as the model does in that pose,
// and its footprint is no larger than the model's: both hold whatever the viewpoint and however
// noisy the descriptors of a cluster 3 m away are. The stable-pose search tries such models
// besides the descriptors' candidates.

#include <mutex>
#include <vector>

#include "core/recognition/frame_context.h"
#include "core/recognition/model_measures.h"

namespace afford::recognition_internal {

// A model whose size fits the cluster in `poses` (indices into its stable poses, the two best
// fits, best first); `mismatch` 0 when exact, 1 at the height's tolerance.
struct SizeFit {
  int model = -1;
  std::vector<size_t> poses;
  double mismatch = 0;
};

// Each model's size in each of its searched poses (FrameContext::SearchedPosesOf, in that
// order), measured once per frame when first needed, by any thread: every unsure cluster
// compares itself with all of them.
class PoseSizes {
 public:
  explicit PoseSizes(const FrameContext& frame);
  const FrameContext& frame() const { return frame_; }
  const std::vector<StandingSize>& Of(int model) const;

 private:
  const FrameContext& frame_;
  mutable std::vector<std::vector<StandingSize>> sizes_;
  mutable std::vector<std::once_flag> measured_;
};

// What a cluster shows of its object's size on its support, and the allowance the noise gives
// it (the cluster's distance scale times the inlier distance).
struct SeenSize {
  StandingSize size;
  double noise = 0;
};
SeenSize SeenSizeOf(const FrameContext& frame, const ClusterInFrame& cluster);

// The models (of those searched in stable poses) whose height in some searched pose is the
// cluster's within 10% and the noise's allowance (SeenSizeOf), and whose footprint there is at
// least the cluster's inner 80% less the same; closest first (in height, then in the footprint's
// inner long extent), at most `most`.
std::vector<SizeFit> SizeCompatibleModels(const PoseSizes& sizes, const ClusterInFrame& cluster,
                                          int most);
// The searched poses of `model` (FrameContext::SearchedPosesOf, in that order) in which it
// stands at least as high as the cluster less 10% and the noise's allowance: an object resting
// in a pose reaches the model's height there, and what a camera sees of it (cut by an
// occluder or the image's border) is never higher.
std::vector<size_t> PosesAsHighAs(const PoseSizes& sizes, const SeenSize& seen, int model);
// The same for a size measured on the support, `noise` the allowance.
std::vector<SizeFit> ModelsOfSize(const PoseSizes& sizes, const StandingSize& seen, double noise,
                                  int most);

}  // namespace afford::recognition_internal
