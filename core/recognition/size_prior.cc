#include "core/recognition/size_prior.h"

#include <algorithm>
#include <cmath>

namespace afford::recognition_internal {
namespace {

constexpr double kHeightShare = 0.1;  // of the model's height: meshes and poses are not exact
constexpr double kFootprintLogTolerance = 0.25;  // a part of the footprint may be hidden
constexpr size_t kPosesPerModel = 2;  // the closest fits: a model's other poses rarely give it

}  // namespace

PoseSizes::PoseSizes(const FrameContext& frame)
    : frame_(frame), sizes_(frame.models().size()), measured_(frame.models().size()) {}

const std::vector<StandingSize>& PoseSizes::Of(int model) const {
  if (const ModelMeasures* measures = frame_.MeasuresOf(model)) return measures->sizes;
  std::call_once(measured_[model], [&] {
    sizes_[model] =
        SizesInPoses(frame_.models()[model], frame_.ShapeOf(model), frame_.SearchedPosesOf(model));
  });
  return sizes_[model];
}

SeenSize SeenSizeOf(const FrameContext& frame, const ClusterInFrame& cluster) {
  return {SizeOnSupport(cluster.points.points(), cluster.support),
          cluster.distance_scale * frame.options().acceptance.inlier_distance_m};
}

std::vector<SizeFit> SizeCompatibleModels(const PoseSizes& sizes, const ClusterInFrame& cluster,
                                          int most) {
  const SeenSize seen = SeenSizeOf(sizes.frame(), cluster);
  return ModelsOfSize(sizes, seen.size, seen.noise, most);
}

std::vector<size_t> PosesAsHighAs(const PoseSizes& sizes, const SeenSize& seen, int model) {
  const std::vector<size_t>& searched = sizes.frame().SearchedPosesOf(model);
  const std::vector<StandingSize>& in_pose = sizes.Of(model);
  std::vector<size_t> poses;
  for (size_t k = 0; k < searched.size(); ++k) {
    const double height = in_pose[k].height_m;
    if (seen.size.height_m <= height + kHeightShare * height + seen.noise)
      poses.push_back(searched[k]);
  }
  return poses;
}

std::vector<SizeFit> ModelsOfSize(const PoseSizes& sizes, const StandingSize& seen, double noise,
                                  int most) {
  std::vector<SizeFit> fits;
  if (most <= 0) return fits;
  const FrameContext& frame = sizes.frame();
  for (size_t m = 0; m < frame.models().size(); ++m) {
    const int model = static_cast<int>(m);
    const std::vector<size_t>& searched = frame.SearchedPosesOf(model);
    const std::vector<StandingSize>& in_pose = sizes.Of(model);
    std::vector<std::pair<double, size_t>> poses;
    for (size_t k = 0; k < searched.size(); ++k) {
      const size_t pose = searched[k];
      const StandingSize& size = in_pose[k];
      const double height_tolerance = kHeightShare * size.height_m + noise;
      const double height_off = std::abs(seen.height_m - size.height_m) / height_tolerance;
      // The camera sees the front of a footprint: the cluster's may be smaller, not larger
      // (its inner 80%: a cluster carries some of the floor round it).
      const bool fits_footprint =
          seen.long_m <= size.long_m + noise && seen.short_m <= size.short_m + noise;
      // Ranked by height, then by the footprint's long side (seen across the view from most
      // directions), both as inner 80%: the samples cover the model as the cluster does its
      // seen side.
      const double long_off =
          std::abs(std::log(std::max(seen.long_m, 1e-3) / std::max(size.inner_long_m, 1e-3))) /
          kFootprintLogTolerance;
      if (height_off <= 1 && fits_footprint) poses.push_back({height_off + long_off, pose});
    }
    if (poses.empty()) continue;
    std::sort(poses.begin(), poses.end());
    SizeFit fit;
    fit.model = model;
    fit.mismatch = poses.front().first;
    for (const auto& [off, pose] : poses) {
      if (fit.poses.size() < kPosesPerModel) fit.poses.push_back(pose);
    }
    fits.push_back(std::move(fit));
  }
  std::stable_sort(fits.begin(), fits.end(),
                   [](const SizeFit& x, const SizeFit& y) { return x.mismatch < y.mismatch; });
  if (fits.size() > static_cast<size_t>(most)) fits.resize(static_cast<size_t>(most));
  return fits;
}

}  // namespace afford::recognition_internal
