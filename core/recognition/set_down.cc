#include "core/recognition/set_down.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "core/base/status_macros.h"
#include "core/geometry/point_sets.h"
#include "core/recognition/icp.h"

namespace afford::recognition_internal {

// Objects on a table rest in stable poses: the best hypothesis is tried set down in the
// nearest ones (turned about its centroid so the pose's up meets the table normal), refined by
// planar ICP so that it stays in the pose it was set down in (a round body would otherwise
// roll off it under ICP). The nearest is also turned about the table normal: an elongated body
// lying on its side (a bottle) fits its near half either way round, and a mug's handle may be
// on any side. A hypothesis that is not confident is tried in every probable pose too.
absl::Status SetDown(const FrameContext& frame, const ClusterInFrame& cluster, size_t best_view,
                     const Eigen::Isometry3f& best_camera_from_view, ObjectHypothesis& best) {
  const RecognitionOptions& options = frame.options();
  const SetDownOptions& set_down = options.set_down;
  const TablePlane& support = cluster.support;
  const float max_sink_m =
      static_cast<float>(options.acceptance.max_sink_m) * cluster.distance_scale;
  const RecognitionModel& model = frame.models()[best.model];
  const std::vector<Eigen::Vector3f> placed =
      Transformed(model.views->views[best_view].points, best_camera_from_view);
  const Eigen::Vector3d pivot = Centroid(placed);
  const Eigen::Vector3d normal = support.normal.cast<double>();
  // A pose sunk into the table is wrong however well it fits (a mug tilted by 50 degrees
  // explains its visible side): then the nearest stable poses are tried however far, set onto
  // the table, and the physical one wins if it is one.
  const bool sunk = frame.LowestOver(support, best.model, best.camera_from_object) < -max_sink_m;
  // Sunk, it is not trusted either: the three nearest poses may all be rare ones (a lying mug
  // fitted with its hidden handle down into the table is nearest to the tilted poses on its
  // rim), so the probable ones are tried too.
  const bool confident = !sunk && best.score >= set_down.confident_score;
  struct Pose {
    size_t index;
    double angle;          // between its up and the table normal, at the best hypothesis
    Eigen::Vector3d seen;  // its up in the camera frame, at the best hypothesis
    bool near = false;     // one of the three nearest: set down from where the best is
    bool turned = false;   // tried turned about the normal too (the nearest; probable ones)
  };
  std::vector<Pose> poses;
  for (size_t i = 0; i < model.stable_ups.size(); ++i) {
    const Eigen::Vector3d seen =
        best.camera_from_object.linear() * model.stable_ups[i].normalized();
    const double angle = std::acos(std::clamp(seen.dot(normal), -1.0, 1.0));
    const bool probable = !confident && i < model.stable_probabilities.size() &&
                          model.stable_probabilities[i] >= set_down.probable_pose_share;
    poses.push_back(
        {i, angle, seen, sunk || angle < set_down.near_angle_deg * M_PI / 180, probable});
  }
  std::stable_sort(poses.begin(), poses.end(), [](const Pose& a, const Pose& b) {
    return a.near != b.near ? a.near : a.angle < b.angle;
  });
  for (size_t i = 0; i < poses.size(); ++i) {
    poses[i].near = poses[i].near && i < static_cast<size_t>(set_down.near_poses);
    poses[i].turned = poses[i].turned || (i == 0 && poses[i].near);
  }
  auto centred = [&](const Eigen::Isometry3d& start) {
    return frame.CentredOver(best.model, cluster, start);
  };
  std::vector<Eigen::Isometry3d> starts;  // camera_from_object to start planar ICP from
  const RoundAxes& round = model.views->round;
  std::vector<double> heights_started;  // of the round axis along the started poses' ups
  for (const Pose& pose : poses) {
    if (!pose.near && !pose.turned) continue;
    // Poses whose ups lie alike about a round axis (a can's sides) set it down alike.
    if (round.axes.size() == 1) {
      const double height = round.axes[0].dot(model.stable_ups[pose.index].normalized());
      if (std::any_of(heights_started.begin(), heights_started.end(),
                      [&](double h) { return std::abs(h - height) < 0.05; })) {
        continue;
      }
      heights_started.push_back(height);
    }
    Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
    turn.linear() = Eigen::Quaterniond::FromTwoVectors(pose.seen, normal).toRotationMatrix();
    turn.translation() = pivot - turn.linear() * pivot;
    Eigen::Isometry3d start = turn * best.camera_from_object;
    // Far turns onto the table: planar ICP does not move across it.
    if (sunk || !pose.near) {
      start.pretranslate(-static_cast<double>(frame.LowestOver(support, best.model, start)) *
                         normal);
    }
    if (!pose.near) start = centred(start);
    starts.push_back(start);
    // A ball set down in any pose, a can turned about its axis, show the same surface again:
    // instead of the turns, one more start centred over the cluster (ICP from there finds
    // a slightly better fit now and then).
    if (round.Everywhere() || (pose.turned && round.About(model.stable_ups[pose.index]))) {
      starts.push_back(centred(start));
      if (round.Everywhere()) break;
      continue;
    }
    if (!pose.turned) continue;
    for (int k = 1; k < set_down.turns; ++k) {  // turned about the normal
      Eigen::Isometry3d about = Eigen::Isometry3d::Identity();
      about.linear() = Eigen::AngleAxisd(2 * M_PI * k / set_down.turns, normal).toRotationMatrix();
      about.translation() = pivot - about.linear() * pivot;
      starts.push_back(centred(about * start));
    }
  }
  IcpOptions planar;
  planar.iterations = options.refinement.icp_iterations;
  planar.max_distance_m = options.refinement.set_down_max_distance_m * cluster.distance_scale;
  planar.plane_normal = support.normal;
  ObjectHypothesis settled = best;
  settled.score = -1;
  for (const Eigen::Isometry3d& start : starts) {
    RETURN_IF_ERROR(frame.CheckBudget());
    // ICP from the surface the camera would see in this pose, not the matched view's.
    const std::optional<Refined> r =
        frame.RefineAndVerifyPose(best.model, cluster, start, planar, IcpSource::kSubsampled);
    if (r && r->verification.score > settled.score) {
      TakeVerification(r->verification, settled);
      settled.camera_from_object = r->camera_from_object;
    }
  }
  // Sunk though it fits: often a hidden part goes into the table (a tilted mug seen well, its
  // handle turned down behind it). Turned about the model's principal axes through its centre
  // the seen surface mostly stays where it is; free ICP from there, kept only if it stays out of
  // the table, and only if clearly better than a stable pose (the handle, hidden, may be
  // anywhere that does not sink: resting on it is what a lying mug does).
  ObjectHypothesis turned = settled;
  if (sunk) {
    const ModelShape& shape = frame.ShapeOf(best.model);
    auto stays_out = [&](const Eigen::Isometry3d& camera_from_object) {
      return frame.LowestOver(support, best.model, camera_from_object) >= -max_sink_m;
    };
    IcpOptions free_icp;
    free_icp.iterations = options.refinement.icp_iterations;
    free_icp.max_distance_m = options.refinement.set_down_max_distance_m * cluster.distance_scale;
    for (int axis = 0; axis < 3; ++axis) {
      if (model.views->round.About(shape.axes.col(axis))) continue;
      for (int k = 1; k < set_down.sunk_turns; ++k) {
        RETURN_IF_ERROR(frame.CheckBudget());
        Eigen::Isometry3d about = Eigen::Isometry3d::Identity();
        about.linear() = Eigen::AngleAxisd(2 * M_PI * k / set_down.sunk_turns, shape.axes.col(axis))
                             .toRotationMatrix();
        about.translation() = shape.centroid - about.linear() * shape.centroid;
        const std::optional<Refined> r =
            frame.RefineAndVerifyPose(best.model, cluster, best.camera_from_object * about,
                                      free_icp, IcpSource::kSubsampled, stays_out);
        if (r && r->verification.score > turned.score) {
          TakeVerification(r->verification, turned);
          turned.camera_from_object = r->camera_from_object;
        }
      }
    }
  }
  if (turned.score > settled.score + set_down.physical_slack) settled = turned;
  const bool settled_physical =
      settled.score >= 0 &&
      frame.LowestOver(support, best.model, settled.camera_from_object) >= -max_sink_m;
  if (settled.score >= best.score - set_down.physical_slack || (sunk && settled_physical))
    best = settled;
  return absl::OkStatus();
}

}  // namespace afford::recognition_internal
