#pragma once
// Stable poses of a rigid object on a horizontal plane (paper 000, section III-A), with the
// probability of each under quasi-static toppling from a uniformly random drop orientation.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/convex_hull.h"

namespace afford {

struct StablePoseOptions {
  // Hull triangles are merged into a planar face while the angle between a triangle's normal
  // and the face's area-weighted normal stays below this (agglomerative clustering, smallest
  // angle first). Scans need a few degrees; CAD meshes merge exactly at any value.
  double coplanar_angle_deg = 2.5;
  // A face is stable when the centre of mass projects inside its support polygon by more than
  // this share of the model's bounding-box diagonal (rounding noise is not stability).
  double min_relative_margin = 1e-6;
};

struct StablePose {
  Eigen::Vector3d up;  // unit, model frame: points away from the table when resting here
  // Rotation that takes the model frame to the table frame (table z up, origin under the
  // centre of mass, support plane z = 0). Yaw is fixed by the shortest rotation of `up` to +Z.
  Eigen::Isometry3d table_from_model = Eigen::Isometry3d::Identity();
  double probability = 0;         // share of drop orientations that settle here
  double stability_margin_m = 0;  // projected centre of mass to nearest support edge
  double com_height_m = 0;        // centre of mass above the table
  double tipping_angle_rad = 0;   // atan(margin / height)
  double support_area_m2 = 0;
  std::vector<Eigen::Vector3d> support_polygon;  // model frame, counter-clockwise about `up`
};

struct StablePoseResult {
  std::vector<StablePose> poses;  // by decreasing probability
  int hull_triangles = 0;
  int planar_faces = 0;
  // Share of drop directions whose toppling walk could not be resolved (should be ~0).
  double unresolved_probability = 0;
};

// `hull` must be the convex hull of the mesh, `center_of_mass` inside it.
StablePoseResult ComputeStablePoses(const ConvexHull& hull, const Eigen::Vector3d& center_of_mass,
                                    const StablePoseOptions& options = {});

// The signed solid angle of triangle (a, b, c) seen from the origin (Van Oosterom & Strackee):
// positive when the triangle is counter-clockwise seen from the origin's far side.
double TriangleSolidAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c);

}  // namespace afford
