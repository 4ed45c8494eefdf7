#pragma once
// Table-top segmentation of an organised cloud (paper 000 §IV): the dominant plane (the
// table), then the objects on it as Euclidean clusters of the points above it, inside the
// table's outline.

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/frames/depth_frame.h"

namespace afford {

struct SegmentationOptions {
  double plane_distance_m = 0.012;  // RANSAC inlier band of the table plane
  int plane_iterations = 300;
  int plane_sample_step_px = 3;        // RANSAC runs on every n-th pixel in x and y
  double min_height_m = 0.008;         // object points start this far above the table
  double max_height_m = 2.5;           // a bookcase standing on a floor
  double cluster_tolerance_m = 0.015;  // objects closer than this stay one cluster
  int min_cluster_points = 250;
  double outline_margin_m = 0.02;  // how far past the table's outline an object may reach
  // A raised surface (a chair's desk, a shelf) inside a cluster: a plane within this tilt of the
  // table's, whose outline covers at least this area (more than any table-top object's face)
  // and which has objects of its own on it.
  double raised_support_min_area_m2 = 0.06;
  double raised_support_min_height_m = 0.1;  // above the table
  double raised_support_max_tilt_deg = 15;
  uint32_t seed = 1;  // RANSAC's sampling
};

struct TablePlane {
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();  // unit, towards the camera
  float offset_m = 0;  // normal . p + offset = 0 on the plane; positive: the camera's side
  int inliers = 0;
  float SignedDistance(const Eigen::Vector3f& p) const { return normal.dot(p) + offset_m; }
};

struct SceneSegmentation {
  TablePlane plane;  // the dominant plane
  // Per pixel: -1 no depth or unassigned, 0 a supporting surface, k + 1 cluster k.
  std::vector<int> labels;
  std::vector<std::vector<int>> clusters;  // pixel indices, largest cluster first
  // The surface each cluster stands on: `plane`, or a raised one found inside furniture
  // standing on it. Clusters past the end of this list stand on `plane`.
  std::vector<TablePlane> cluster_supports;
  int raised_supports = 0;  // how many raised surfaces carry clusters
  // The sensor's noise in this frame across the dominant plane, scaled to 1 m (it grows with
  // the square of the depth): the robust spread (1.4826 x median) of the plane's inliers'
  // distances to it over z^2. Measured, not assumed: a RealSense is noisier than a Kinect at
  // the same distance. 0 when too few inliers were sampled.
  float depth_noise_at_1m = 0;
  // The same along the camera's rays (the sensor's depth error, what clusters and verification
  // allow for): the plane's spread scaled by each pixel's depth over the camera's height above
  // the plane. At least depth_noise_at_1m.
  float axial_noise_at_1m = 0;

  const TablePlane& SupportOf(size_t cluster) const {
    return cluster < cluster_supports.size() ? cluster_supports[cluster] : plane;
  }
};

// The dominant plane: RANSAC on a pixel subsample, refitted by least squares on every
// inlier. FAILED_PRECONDITION when no plane holds at least 5% of the valid points.
absl::StatusOr<TablePlane> FindTablePlane(const OrganizedCloud& cloud,
                                          const SegmentationOptions& options = {});

// Euclidean clusters of the given pixels' points (closer than `tolerance_m` through each other),
// computed on voxels of half the tolerance; `keep`, when given, drops voxels by their first
// point. Clusters of at least `min_pixels` pixels, largest first, each in the given order.
std::vector<std::vector<int>> ClusterPixels(
    const OrganizedCloud& cloud, const std::vector<int>& pixels, float tolerance_m, int min_pixels,
    const std::function<bool(const Eigen::Vector3f&)>& keep = {});

// The table, the clusters above it inside its outline, and the clusters standing on raised
// surfaces found inside large clusters (one level: the floor is often the dominant plane, and
// the objects stand on a desk above it).
// FAILED_PRECONDITION when no plane with at least 5% of the valid points is found.
absl::StatusOr<SceneSegmentation> SegmentScene(const OrganizedCloud& cloud,
                                               const SegmentationOptions& options = {});

}  // namespace afford
