#include "core/mass_properties.h"

#include "core/flat_id_set.h"

#include <cmath>
#include <algorithm>
#include <vector>

#include <Eigen/Geometry>

namespace afford {
namespace {

uint64_t EdgeKey(int from, int to) {
  return (static_cast<uint64_t>(static_cast<uint32_t>(from)) << 32) | static_cast<uint32_t>(to);
}

}  // namespace

bool IsWatertight(const TriangleMesh& mesh) {
  std::vector<uint64_t> directed;
  directed.reserve(mesh.faces.size() * 3);
  FlatIdSet edges(mesh.faces.size() * 3);
  for (const Eigen::Vector3i& f : mesh.faces) {
    for (int c = 0; c < 3; ++c) {
      const uint64_t key = EdgeKey(f[c], f[(c + 1) % 3]);
      const int id = static_cast<int>(directed.size());
      if (edges.FindOrInsert(HashMix(kHashSeed, key), id,
                             [&](int other) { return directed[other] == key; }) != id) {
        return false;  // the same directed edge twice: non-manifold or inconsistently oriented
      }
      directed.push_back(key);
    }
  }
  for (const uint64_t key : directed) {
    const uint64_t reverse = EdgeKey(static_cast<int>(key & 0xffffffffu), static_cast<int>(key >> 32));
    if (edges.Find(HashMix(kHashSeed, reverse), [&](int other) { return directed[other] == reverse; }) < 0) {
      return false;  // a boundary edge: the surface is open
    }
  }
  return !mesh.faces.empty();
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
