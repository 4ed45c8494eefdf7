#pragma once
// Rotational symmetry of a model: the axes about which it is round. A turn about such an axis
// gives the same surface, so recognition does not try it.

#include <Eigen/Geometry>
#include <vector>

namespace afford {

// The axes (model frame, through `centre`) about which a model is round: turned about one by
// any angle, it covers itself (a can, a bottle, a bowl about their axes; a ball about every
// axis).
struct RoundAxes {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> axes;  // unit
  // Round about two axes is round about every one: a ball.
  bool Everywhere() const { return axes.size() >= 2; }
  // Whether turning about `direction` (model frame, through the centre) changes nothing: it
  // lies within 3 degrees of a round axis.
  bool About(const Eigen::Vector3d& direction) const;
};

// Tried about each principal axis of `surface` (points on every side of the model, model frame,
// at least 100): each of three turns (by 25, 90 and 155 degrees: no polygon's symmetry has them
// all) must bring 99% of a sample of the points within `tolerance_m` (plus 1.5 times the points'
// median gap) of the points. A mug's handle, a box's corners, fail.
RoundAxes FindRoundAxes(const std::vector<Eigen::Vector3f>& surface, double tolerance_m = 0.003);

}  // namespace afford
