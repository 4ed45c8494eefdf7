#pragma once
// Volume and centre of mass of a mesh as a uniform-density solid.

#include <string>

#include "core/geometry/mesh.h"

namespace afford {

struct MassProperties {
  // Every edge is shared by exactly two faces, in opposite directions (closed, oriented,
  // manifold): only then is the enclosed volume defined.
  bool watertight = false;
  double volume_m3 = 0;  // 0 when not watertight
  double surface_area_m2 = 0;
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
  // "solid": centroid of the enclosed volume (uniform density).
  // "surface": the mesh is open (or encloses no volume), so the centroid of the surface is used,
  // i.e. a thin shell of uniform areal density. This is the right model for thin-walled objects
  // (cups, bins, chairs modelled as sheets) and is always inside the convex hull.
  std::string center_of_mass_method;
};

MassProperties ComputeMassProperties(const TriangleMesh& mesh);

// True when every directed edge appears once and its reverse appears once.
bool IsWatertight(const TriangleMesh& mesh);

}  // namespace afford
