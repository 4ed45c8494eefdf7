#pragma once
// Affordances of an object no model explains, from the shape the camera sees of it. The
// visible points of a cluster standing on a support are measured in the support's frame for
// what each affordance means physically — a level top large enough to carry a load, a top at
// seat height, a basin below a rim that would hold what is poured in, a round cross-section
// about a horizontal axis tangent to the support, a narrow base under a tall top — and a
// logistic model per affordance turns the measures into the probability that the affordance
// is available as the object stands. The model is fitted on partial views of labelled meshes
// rendered in their stable poses with sensor noise (bench/shape_affordance_eval), and is
// judged on categories and sources it was not fitted on (docs/evaluation.md).

#include <Eigen/Core>
#include <array>
#include <vector>

#include "core/affordance/affordances.h"

namespace afford {

// What the visible points say, in metres and radians, in the support's frame (z up).
struct ObservedShape {
  int points = 0;
  double height_m = 0;               // of the highest points above the support
  double length_m = 0, width_m = 0;  // the footprint's extents, longer first
  double top_height_m = 0;           // the highest level the top view shows
  double top_level_share = 0;        // share of the top view's cells at that level
  double top_area_m2 = 0;            // their area
  double seat_area_m2 = 0;           // a level patch of the top view at seat height (0.35-0.6 m)
  double basin_share = 0;            // share of the top view below a rim on both sides
  double basin_depth_m = 0;          // how far below the rim the basin lies (median)
  double outline_roundness = 0;      // circle fit residual of the top view's outline / radius
  double lying_roundness = 0;        // circle fit residual across the long axis / radius
  double lying_tangency = 0;         // |circle centre height - radius| / radius
  double lying_radius_ratio = 0;     // that circle's radius / half the height
  double tipping_rad = 0;            // atan(half the narrower extent / half the height)
};

// `points`: the cluster's points in the camera frame; the support plane n.p + offset = 0 with
// n towards the camera. Fewer than 20 points give a shape of zeros (points = their count).
ObservedShape MeasureObservedShape(const std::vector<Eigen::Vector3f>& points,
                                   const Eigen::Vector3f& support_normal, float support_offset);

inline constexpr int kShapeFeatureCount = 17;
// The classifier's inputs: the measures, their logs and ratios, how near the top is to seat
// height and the area of a level patch there.
std::array<double, kShapeFeatureCount> ShapeFeatures(const ObservedShape& shape);

// One logistic model per affordance on standardised features.
struct ShapeAffordanceModel {
  std::array<double, kShapeFeatureCount> mean{}, scale{};
  struct Weights {
    std::array<double, kShapeFeatureCount> w{};
    double bias = 0;
    bool trained = false;  // no examples of both kinds: no answer
  };
  std::array<Weights, kAffordanceCount> affordance;
};

struct ShapeSample {
  ObservedShape shape;
  std::array<int, kAffordanceCount> available{};  // 1 available, 0 not, -1 unknown
  double weight = 1;
};

// Fits the model: L2-regularised logistic regression by Newton's method on the samples as
// weighted, so that its probabilities follow how often each affordance is there; with
// `balance_classes` each class of an affordance carries half its weight instead (rare
// affordances found more often, probabilities no longer calibrated).
ShapeAffordanceModel FitShapeAffordanceModel(const std::vector<ShapeSample>& samples,
                                             double l2 = 1.0, bool balance_classes = false);

// Probability that each affordance is available as the object stands; -1 for an affordance
// the model has no answer for.
std::array<double, kAffordanceCount> PredictShapeAffordances(const ShapeAffordanceModel& model,
                                                             const ObservedShape& shape);

// The model fitted on every labelled view (core/affordance/observed_shape_model.cc, written
// by bench/shape_affordance_eval).
const ShapeAffordanceModel& DefaultShapeAffordanceModel();

}  // namespace afford
