#pragma once
// Procedural meshes with known geometry, in metres: the viewing sphere of recognition and of the
// pose descriptors, test ground truth, and the parts the demo models are built from.

#include <string>
#include <utility>
#include <vector>

#include "core/geometry/mesh.h"

namespace afford {

TriangleMesh MakeBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max);
TriangleMesh MakeRegularTetrahedron(double edge_m);
TriangleMesh MakeIcosphere(double radius_m, int subdivisions);
// Surface of revolution about +Z of a profile of (radius, z) points that starts and ends on
// the axis (radius 0): closed and watertight.
TriangleMesh MakeLathe(const std::vector<Eigen::Vector2d>& profile, int segments);
TriangleMesh MakeCylinder(double radius_m, double height_m, int segments);
TriangleMesh MakeTorus(double major_radius_m, double minor_radius_m, int major_segments,
                       int minor_segments);

// Flips every face when the enclosed signed volume is negative (inward-facing).
void OrientOutward(TriangleMesh& mesh);
void TransformMesh(TriangleMesh& mesh, const Eigen::Matrix3d& rotation,
                   const Eigen::Vector3d& translation);

}  // namespace afford
