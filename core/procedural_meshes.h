#pragma once
// Procedural meshes with known geometry: test ground truth and the demo models that the server
// registers on a new database. Units are metres; demo models stand upright with +Z up and
// rest on z = 0.

#include <string>
#include <utility>
#include <vector>

#include "core/mesh.h"
#include "core/part_labels.h"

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

struct DemoModel {
  std::string name;
  std::string category;
  TriangleMesh mesh;
  std::vector<PartLabel> part_labels;  // one per vertex; empty for models without parts
};

// box, can, ball, mug, bowl, bottle, chair, stool, table, then the tools hammer, knife,
// spoon, spatula. Mug, bowl, bottle, can and the tools carry part labels (paper 001): mug
// handle Grasp, outside Wrap-grasp, inside Contain; hammer handle Grasp, head Pound; knife
// blade Cut, handle Grasp; spoon bowl Scoop, handle Grasp; spatula blade Support, handle
// Grasp.
std::vector<DemoModel> MakeDemoModels();

}  // namespace afford
