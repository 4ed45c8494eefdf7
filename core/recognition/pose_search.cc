#include "core/recognition/pose_search.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "core/base/status_macros.h"
#include "core/geometry/point_sets.h"
#include "core/recognition/icp.h"

namespace afford::recognition_internal {

std::optional<SearchStart> StartSearchAt(const FrameContext& frame, const ClusterInFrame& cluster,
                                         int model, Eigen::Isometry3d start) {
  const CandidateOptions& options = frame.options().candidates;
  const Eigen::Vector3d normal = cluster.support.normal.cast<double>();
  IcpOptions coarse;
  coarse.iterations = options.coarse_icp_iterations;
  coarse.max_distance_m = options.coarse_icp_max_distance_m * cluster.distance_scale;
  coarse.plane_normal = cluster.support.normal;
  start.pretranslate(-static_cast<double>(frame.LowestOver(cluster.support, model, start)) *
                     normal);
  start = frame.CentredOver(model, cluster, start);
  const ModelView& view = frame.SeenView(model, start);
  const Eigen::Isometry3f camera_from_view = (start * view.view_from_model.inverse()).cast<float>();
  const IcpResult moved = AlignIcp(
      frame.PointsInImage(view, camera_from_view, static_cast<size_t>(options.coarse_icp_points)),
      cluster.points, camera_from_view, coarse);
  if (!moved.converged) return std::nullopt;
  const std::vector<Eigen::Vector3f> probe = frame.PointsInImage(
      view, moved.target_from_source, static_cast<size_t>(options.overlap_points));
  if (probe.empty()) return std::nullopt;
  return SearchStart{Overlap(probe, moved.target_from_source, cluster.points,
                             options.overlap_distance_m * cluster.distance_scale),
                     moved.target_from_source.cast<double>() * view.view_from_model};
}

// The candidates' views come from the descriptors' k nearest, and those can all miss the
// object's side: a lying mug seen from its handle's side matches the can's and the bottle's
// views, and ICP from a view 30 degrees off stops short of the true pose, which then scores
// 0.97-1.0 where the answer scored 0.75-0.93. So an unconfident cluster is searched in the
// stable poses themselves: each probable pose of each candidate model, stood on the table under
// the cluster, turned about the normal in `search_turns` steps, a few coarse planar ICP steps,
// and the model's best by overlap refined and verified.
std::vector<SearchedModel> ModelsToSearch(const FrameContext& frame, const PoseSizes& sizes,
                                          const ClusterInFrame& cluster,
                                          const std::vector<Candidate>& candidates) {
  const PoseSearchOptions& search = frame.options().search;
  std::vector<char> searched(frame.models().size(), 0);
  std::vector<SearchedModel> out;
  const SeenSize seen = SeenSizeOf(frame, cluster);
  int models_searched = 0;
  for (const Candidate& candidate : candidates) {
    const int m = candidate.model;
    if (searched[m] || models_searched >= search.models) continue;
    searched[m] = 1;
    ++models_searched;
    std::vector<size_t> poses = PosesAsHighAs(sizes, seen, m);
    if (!poses.empty()) out.push_back({m, std::move(poses)});
  }
  // The descriptors of a noisy or distant cluster can miss its model altogether; models of its
  // size are searched too, in the poses that give it.
  for (const SizeFit& fit : ModelsOfSize(sizes, seen.size, seen.noise, search.size_models)) {
    if (searched[fit.model]) continue;
    searched[fit.model] = 1;
    out.push_back({fit.model, fit.poses});
  }
  return out;
}

absl::StatusOr<std::vector<Refined>> SearchModel(const FrameContext& frame,
                                                 const ClusterInFrame& cluster,
                                                 const SearchedModel& searched) {
  const RecognitionOptions& options = frame.options();
  const PoseSearchOptions& search = options.search;
  const Eigen::Vector3d normal = cluster.support.normal.cast<double>();
  const int m = searched.model;
  const RecognitionModel& model = frame.models()[m];
  const ModelShape& shape = frame.ShapeOf(m);
  std::vector<SearchStart> starts;
  const RoundAxes& round = model.views->round;
  for (const size_t i : searched.poses) {
    RETURN_IF_ERROR(frame.CheckBudget());
    if (round.Everywhere() && i != searched.poses.front()) break;  // every pose the same
    const Eigen::Matrix3d upright =
        Eigen::Quaterniond::FromTwoVectors(model.stable_ups[i].normalized(), normal)
            .toRotationMatrix();
    const int turns = round.About(model.stable_ups[i]) ? 1 : search.turns;
    for (int k = 0; k < turns; ++k) {
      Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
      start.linear() =
          Eigen::AngleAxisd(2 * M_PI * k / search.turns, normal).toRotationMatrix() * upright;
      start.translation() = cluster.centroid - start.linear() * shape.centroid;
      if (std::optional<SearchStart> s = StartSearchAt(frame, cluster, m, start))
        starts.push_back(*s);
    }
  }
  const size_t refined =
      std::min<size_t>(starts.size(), static_cast<size_t>(std::max(search.refined, 0)));
  std::partial_sort(
      starts.begin(), starts.begin() + refined, starts.end(),
      [](const SearchStart& a, const SearchStart& b) { return a.overlap > b.overlap; });
  IcpOptions planar;
  planar.iterations = options.refinement.icp_iterations;
  planar.max_distance_m = options.refinement.icp_max_distance_m * cluster.distance_scale;
  planar.plane_normal = cluster.support.normal;
  std::vector<Refined> finds;
  for (size_t i = 0; i < refined; ++i) {
    RETURN_IF_ERROR(frame.CheckBudget());
    if (std::optional<Refined> r = frame.RefineAndVerifyPose(
            m, cluster, starts[i].camera_from_object, planar, IcpSource::kInImage)) {
      finds.push_back(*std::move(r));
    }
  }
  return finds;
}

void TakeSearchFinds(const FrameContext& frame, int model, const std::vector<Refined>& finds,
                     ObjectHypothesis& best) {
  for (const Refined& r : finds) {
    if (r.verification.score > best.score &&
        r.verification.score >= frame.options().search.min_score) {
      TakeVerification(r.verification, best);
      best.model = model;
      best.camera_from_object = r.camera_from_object;
    }
  }
}

}  // namespace afford::recognition_internal
