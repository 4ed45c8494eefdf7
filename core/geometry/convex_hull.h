#pragma once
// 3D convex hull (qhull), as a closed triangle mesh with outward-facing triangles.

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

}  // namespace afford
