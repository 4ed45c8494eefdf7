#pragma once
// 3D convex hull (qhull), as a closed triangle mesh with outward-facing triangles; and the
// plane's convex hull and distance inside a convex polygon.

#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"

namespace afford {

struct ConvexHull {
  TriangleMesh mesh;  // triangles counter-clockwise seen from outside
  double volume_m3 = 0;
  double area_m2 = 0;
};

// INVALID_ARGUMENT when the points span no volume (fewer than 4 points, all on a plane or a
// line): such a mesh cannot rest on a table in a meaningful way.
absl::StatusOr<ConvexHull> ComputeConvexHull(const std::vector<Eigen::Vector3d>& points);

// The convex hull of points in a plane (Andrew's monotone chain): counter-clockwise, without
// repeated or collinear points; fewer than 3 points come back as they are, deduplicated.
std::vector<Eigen::Vector2d> ConvexHull2d(std::vector<Eigen::Vector2d> points);

// Signed distance of `p` to the boundary of a counter-clockwise convex polygon: positive
// inside; infinity for a polygon without edges.
double SignedDistanceInside(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p);

}  // namespace afford
