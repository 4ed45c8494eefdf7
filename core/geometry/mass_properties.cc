#include "core/geometry/mass_properties.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/base/keyed_rows.h"

namespace afford {
namespace {}  // namespace

bool IsWatertight(const TriangleMesh& mesh) {
  if (mesh.faces.empty()) return false;
  // Row v lists the targets of the directed edges leaving vertex v.
  const size_t corners = mesh.faces.size() * 3;
  KeyedRows outgoing(
      static_cast<int>(mesh.vertices.size()), corners,
      [&](size_t i) { return mesh.faces[i / 3][i % 3]; },
      [&](size_t i) { return mesh.faces[i / 3][(i % 3 + 1) % 3]; });
  for (int v = 0; v < outgoing.num_keys(); ++v) {
    std::sort(outgoing.begin(v), outgoing.end(v));
    // The same directed edge twice: non-manifold, or neighbours oriented inconsistently.
    if (std::adjacent_find(outgoing.begin(v), outgoing.end(v)) != outgoing.end(v)) return false;
  }
  for (int v = 0; v < outgoing.num_keys(); ++v) {
    for (const int* w = outgoing.begin(v); w != outgoing.end(v); ++w) {
      // No reverse edge: a boundary, so the surface is open.
      if (!std::binary_search(outgoing.begin(*w), outgoing.end(*w), v)) return false;
    }
  }
  return true;
}

MassProperties ComputeMassProperties(const TriangleMesh& mesh) {
  MassProperties props;
  // Origin at the bounding-box centre keeps the signed tetrahedra small and well conditioned.
  const BoundingBox box = ComputeBoundingBox(mesh.vertices);
  const Eigen::Vector3d origin = 0.5 * (box.min + box.max);
  double signed_volume = 0;
  Eigen::Vector3d volume_moment = Eigen::Vector3d::Zero();
  Eigen::Vector3d area_moment = Eigen::Vector3d::Zero();
  for (int f = 0; f < static_cast<int>(mesh.faces.size()); ++f) {
    const Eigen::Vector3i& t = mesh.faces[f];
    const Eigen::Vector3d a = mesh.vertices[t[0]] - origin;
    const Eigen::Vector3d b = mesh.vertices[t[1]] - origin;
    const Eigen::Vector3d c = mesh.vertices[t[2]] - origin;
    const double v = a.dot(b.cross(c)) / 6.0;
    signed_volume += v;
    volume_moment += v * (a + b + c) / 4.0;
    const double area = 0.5 * (b - a).cross(c - a).norm();
    props.surface_area_m2 += area;
    area_moment += area * (a + b + c) / 3.0;
  }
  props.watertight = IsWatertight(mesh);
  // A closed surface that encloses almost nothing (two coincident sheets) has no usable solid.
  const double scale = box.Diagonal();
  const bool has_volume = std::abs(signed_volume) > 1e-9 * scale * scale * scale;
  if (props.watertight && has_volume) {
    // Inward-facing closed surfaces give a negative volume; the centroid formula is unchanged.
    props.volume_m3 = std::abs(signed_volume);
    props.center_of_mass = origin + volume_moment / signed_volume;
    props.center_of_mass_method = "solid";
  } else {
    props.center_of_mass = origin + area_moment / props.surface_area_m2;
    props.center_of_mass_method = "surface";
  }
  return props;
}

}  // namespace afford
