#pragma once
// A triangle mesh in metres, in the model's own frame.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace afford {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  // Counter-clockwise seen from outside where the surface is oriented.
  std::vector<Eigen::Vector3i> faces;

  Eigen::Vector3d FaceNormal(int f) const;  // unit normal; zero for a degenerate face
  double FaceArea(int f) const;
};

struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  Eigen::Vector3d Extent() const { return max - min; }
  double Diagonal() const { return Extent().norm(); }
};

BoundingBox ComputeBoundingBox(const std::vector<Eigen::Vector3d>& points);

// Welds vertices at identical positions and drops faces whose corners repeat or whose area is
// at most `min_area_m2`, then removes vertices no face uses. Says what it changed.
struct CleanupReport {
  int merged_vertices = 0;
  int dropped_degenerate_faces = 0;
  int dropped_duplicate_faces = 0;
  int unused_vertices = 0;  // removed: referenced by no remaining face
};
CleanupReport WeldAndDropDegenerate(TriangleMesh& mesh, double min_area_m2);

// Appends `other` to `mesh` (vertex indices shifted).
void AppendMesh(TriangleMesh& mesh, const TriangleMesh& other);

}  // namespace afford
