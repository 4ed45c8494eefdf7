#include "core/geometry/primitives.h"

#include <Eigen/Geometry>
#include <cmath>
#include <map>

namespace afford {

void OrientOutward(TriangleMesh& mesh) {
  double signed_volume = 0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    signed_volume += mesh.vertices[f[0]].dot(mesh.vertices[f[1]].cross(mesh.vertices[f[2]]));
  }
  if (signed_volume < 0) {
    for (Eigen::Vector3i& f : mesh.faces) std::swap(f[1], f[2]);
  }
}

void TransformMesh(TriangleMesh& mesh, const Eigen::Matrix3d& rotation,
                   const Eigen::Vector3d& translation) {
  for (Eigen::Vector3d& v : mesh.vertices) v = rotation * v + translation;
}

TriangleMesh MakeBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
  TriangleMesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back(i & 1 ? max.x() : min.x(), i & 2 ? max.y() : min.y(),
                               i & 4 ? max.z() : min.z());
  }
  // Two triangles per side, counter-clockwise seen from outside.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.faces.emplace_back(q[0], q[1], q[2]);
    mesh.faces.emplace_back(q[0], q[2], q[3]);
  }
  return mesh;
}

TriangleMesh MakeRegularTetrahedron(double edge_m) {
  TriangleMesh mesh;
  const double s = edge_m / (2.0 * std::sqrt(2.0));
  mesh.vertices = {{s, s, s}, {s, -s, -s}, {-s, s, -s}, {-s, -s, s}};
  mesh.faces = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
  OrientOutward(mesh);
  return mesh;
}

TriangleMesh MakeIcosphere(double radius_m, int subdivisions) {
  TriangleMesh mesh;
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  mesh.vertices = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                   {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  mesh.faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Eigen::Vector3d& v : mesh.vertices) v.normalize();
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      mesh.vertices.push_back((mesh.vertices[a] + mesh.vertices[b]).normalized());
      const int id = static_cast<int>(mesh.vertices.size()) - 1;
      midpoint[key] = id;
      return id;
    };
    std::vector<Eigen::Vector3i> next;
    for (const Eigen::Vector3i& f : mesh.faces) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      next.emplace_back(f[0], ab, ca);
      next.emplace_back(f[1], bc, ab);
      next.emplace_back(f[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    mesh.faces = std::move(next);
  }
  for (Eigen::Vector3d& v : mesh.vertices) v *= radius_m;
  OrientOutward(mesh);
  return mesh;
}

TriangleMesh MakeLathe(const std::vector<Eigen::Vector2d>& profile, int segments) {
  TriangleMesh mesh;
  const int n = static_cast<int>(profile.size());
  // Ring i has one vertex on the axis (poles) or `segments` vertices.
  std::vector<int> ring_start(n);
  for (int i = 0; i < n; ++i) {
    ring_start[i] = static_cast<int>(mesh.vertices.size());
    const double r = profile[i].x(), z = profile[i].y();
    if (r == 0) {
      mesh.vertices.emplace_back(0, 0, z);
      continue;
    }
    for (int s = 0; s < segments; ++s) {
      const double a = 2.0 * M_PI * s / segments;
      mesh.vertices.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  }
  auto at = [&](int i, int s) {
    return profile[i].x() == 0 ? ring_start[i] : ring_start[i] + (s % segments);
  };
  for (int i = 0; i + 1 < n; ++i) {
    for (int s = 0; s < segments; ++s) {
      const int a = at(i, s), b = at(i, s + 1), c = at(i + 1, s + 1), d = at(i + 1, s);
      if (a != b) mesh.faces.emplace_back(a, b, c);
      if (c != d) mesh.faces.emplace_back(a, c, d);
    }
  }
  OrientOutward(mesh);
  return mesh;
}

TriangleMesh MakeCylinder(double radius_m, double height_m, int segments) {
  return MakeLathe({{0, 0}, {radius_m, 0}, {radius_m, height_m}, {0, height_m}}, segments);
}

TriangleMesh MakeTorus(double major_radius_m, double minor_radius_m, int major_segments,
                       int minor_segments) {
  TriangleMesh mesh;
  for (int i = 0; i < major_segments; ++i) {
    const double u = 2.0 * M_PI * i / major_segments;
    for (int j = 0; j < minor_segments; ++j) {
      const double v = 2.0 * M_PI * j / minor_segments;
      const double r = major_radius_m + minor_radius_m * std::cos(v);
      mesh.vertices.emplace_back(r * std::cos(u), r * std::sin(u), minor_radius_m * std::sin(v));
    }
  }
  auto id = [&](int i, int j) {
    return (i % major_segments) * minor_segments + (j % minor_segments);
  };
  for (int i = 0; i < major_segments; ++i) {
    for (int j = 0; j < minor_segments; ++j) {
      mesh.faces.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      mesh.faces.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  }
  OrientOutward(mesh);
  return mesh;
}

}  // namespace afford
