#pragma once
// What recognition of a frame can be told, one struct per stage, with the defaults it is tuned
// to (the held-out evaluation in docs/recognition.md is measured with them).

#include <chrono>
#include <functional>
#include <optional>

#include "core/recognition/model_views.h"
#include "core/recognition/view_descriptors.h"

namespace afford {

// Matching a cluster's signatures against the catalogue of model views.
struct MatchingOptions {
  ViewDescriptor descriptor = ViewDescriptor::kCvfh;
  int k_neighbours = 5;
  // Besides the k nearest views, the nearest view of up to `max_other_models` other models is
  // a candidate too when its histogram distance is within this multiple of the nearest one's:
  // a similar model (a can beside a bottle) must not be crowded out of the k, and the work
  // per cluster must not grow with the catalogue.
  double other_model_distance_ratio = 2.0;
  int max_other_models = 4;
};

// The coarse alignment of each candidate view: its roll-aligned poses, moved by a few ICP
// steps on a few points, ranked by how much of the view then overlaps the cluster.
struct CandidateOptions {
  int coarse_icp_iterations = 4;
  int coarse_icp_points = 50;
  float coarse_icp_max_distance_m = 0.03f;
  int overlap_points = 100;           // view points the overlap check moves
  float overlap_distance_m = 0.015f;  // a moved point this near the cluster overlaps it
  // This many candidates go on to ICP and verification, each model's best first (ICP
  // dominates recognition time); then this many more of the best model's.
  int max_icp_hypotheses = 6;
  int leader_hypotheses = 3;
};

// ICP from each hypothesis's start, free or planar (set down on the support).
struct RefinementOptions {
  int icp_iterations = 20;
  int icp_points = 200;  // view points ICP uses (all are used for verification)
  float icp_max_distance_m = 0.02f;
  // Planar ICP in a stable pose, and free ICP from a sunk pose's turns: from starts already
  // close, a nearer cut-off keeps a hidden part from being pulled onto neighbouring points.
  float set_down_max_distance_m = 0.01f;
};

// What an answer must satisfy (verification: see verification.h).
struct AcceptanceOptions {
  double inlier_distance_m = 0.008;
  double min_score = 0.45;  // below this a cluster stays unrecognised
  // And both halves of the score must hold on their own: an object that is not in the
  // database gets some model fitted to it, which either the frame contradicts (a bottle where
  // the table shows through: low support) or which covers only part of it (a bottle on a
  // box: little of the cluster explained).
  double min_model_support = 0.75;
  double min_cluster_explained = 0.6;
  // No answer reaches further than this below its support plane: a pose sunk into the table
  // is wrong, and a model fitted to furniture beyond the table (a chair's leg on the floor,
  // seen past the table's edge) reaches far below it. Above it is allowed: an object may
  // stand on another.
  double max_sink_m = 0.02;
  // A made object is its mesh's size within a few percent (the benchmarks render objects
  // stretched by up to 3% per axis): an answer whose model fits best grown or shrunk by more
  // than this (FittedScale) is another object of its shape, a 22 cm ball is not the 24 cm
  // one. The service returns it as an unknown object.
  double max_scale_error = 0.06;
};

// A well supported object explaining less of its cluster than `below_explained` is split off
// it: the rest, clustered again (tolerance, minimum pixels, as the segmentation does), is
// recognised in a further pass, at most `max_passes`. The object is then judged on its
// cluster less the parts recognised as objects themselves, so that a model explaining part of
// an unknown object (a mug on a box's face) gains nothing from the split.
struct SplitOptions {
  double below_explained = 0.8;
  int max_passes = 2;
  double tolerance_m = 0.015;
  int min_pixels = 250;
  double resting_m = 0.02;  // split and split-off objects reach down to the support this near
  // A cluster pixel farther than this many inlier distances from the object's seen surface is
  // left unexplained, to be clustered again.
  double unexplained_inliers = 1.5;
  // An object with less than this share of its seen surface inside the image is not split,
  // nor split off: part of it is not judged.
  double seen_whole_share = 0.95;
  // A cluster refused outright (no model both fits it and is borne out by the frame) is cut
  // into its convex parts where touching objects meet in a concave crease, and each part of at
  // least `min_pixels` is recognised in the next pass (convex_parts.h): supervoxels about
  // `convex_patch_m` wide (times the frame's distance scale) join where they meet convex or
  // within `convex_tolerance_deg` of flat.
  bool convex_parts = true;
  float convex_patch_m = 0.015f;
  float convex_tolerance_deg = 10;
};

// Two objects stacked make one cluster, which no single model explains well: a cluster whose
// best answer is less than `below_confidence` likely right is also tried as two, split at the
// height where its outline changes width most (a soup can on a wider can; as wide objects are
// not told apart), when some model stands as high as each part. Below that height the lower
// object stands alone; recognised there, resting and reaching up to that height, it is split
// off the whole cluster as touching objects are, and the pair replaces the whole's answer when
// both are likely right and the lower one likelier than the whole's answer. The outline is
// measured in slices `slice_m` thick, its width (across the camera's view, the 2nd to the 98th
// percentile) compared over `window_m` above and below each height at least `margin_m` from
// the cluster's bottom and top; a step is at least `min_step_m` (times the distance scale) and
// `min_step_share` of the wider side, and each edge moves by at least `min_edge_shift_m` (times
// the distance scale): beside a taller object, a shorter one's top leaves the taller one's edge
// straight. `below_confidence` 0, or fewer than two split rounds: no cluster is tried.
// Objects as wide as each other (a can on the same can) show no step; with `by_size` such a
// cluster is cut where a registered model would end (StackingHeightBySize), and the pair
// stands only when what stands on the lower object is likely right on its own evidence: any
// tall cylinder is two shorter ones. Off by default: it costs frames with unsure clusters of
// touching objects time, and only scenes that hold such stacks gain.
struct StackingOptions {
  double below_confidence = 0.5;
  bool by_size = false;
  double slice_m = 0.01;
  double margin_m = 0.03;
  double window_m = 0.03;
  double min_step_m = 0.012;
  double min_step_share = 0.15;
  double min_edge_shift_m = 0.005;
  int min_slice_pixels = 20;  // a slice with fewer pixels gives no width
};

// The best hypothesis set down in the stable poses nearest to it (within `near_angle_deg`, at
// most `near_poses`, or however far when it sinks into the support), also turned about the
// support normal in `turns` steps of a full turn: a mug's handle or a bottle's neck may be on
// any side. Below `confident_score` every stable pose at least `probable_pose_share` probable
// is tried the same way (the pose search takes the same share): a mug lying on its side is
// matched to the mirror pose and no turn of it reaches the right one. A sunk hypothesis is also
// tried turned about each of the model's principal axes in `sunk_turns` steps (a hidden handle
// turned down into the table). A set-down pose wins unless it scores `physical_slack` worse.
struct SetDownOptions {
  int turns = 4;
  double confident_score = 0.95;
  double probable_pose_share = 0.05;
  int sunk_turns = 6;
  double near_angle_deg = 45;
  int near_poses = 3;
  double physical_slack = 0.03;
};

// Below `below_score` a cluster is also searched in the probable stable poses of up to
// `models` of its candidates' models, each turned about the support normal in `turns` steps;
// each model's `refined` best by coarse overlap are refined. 0 turns: no search. An answer it
// finds must score `min_score`: with this many starts some model can be made to fit part of an
// unknown object (a mug on a box's face).
struct PoseSearchOptions {
  double below_score = 0.9;
  int turns = 12;
  int models = 2;
  // And up to this many more whose size fits the cluster's (size_prior.h), in the (at most
  // two) poses that give that size best.
  int size_models = 8;
  int refined = 2;
  double min_score = 0.8;
};

struct RecognitionOptions {
  MatchingOptions matching;
  CandidateOptions candidates;
  RefinementOptions refinement;
  AcceptanceOptions acceptance;
  SplitOptions split;
  StackingOptions stacking;
  SetDownOptions set_down;
  PoseSearchOptions search;
  ViewOptions views;  // how clusters are downsampled and described, as the views were
  std::optional<std::chrono::steady_clock::time_point> deadline;
  std::function<bool()> cancelled;  // polled between steps; true stops with CANCELLED
  int threads = 2;                  // clusters are recognised in parallel
};

}  // namespace afford
