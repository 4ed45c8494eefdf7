#include "core/geometry/mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include "core/base/flat_id_set.h"
#include "core/base/keyed_rows.h"

namespace afford {
namespace {

uint64_t HashPosition(const Eigen::Vector3d& v) {
  uint64_t h = kHashSeed;
  for (int c = 0; c < 3; ++c) {
    double d = v[c];
    if (d == 0.0) d = 0.0;  // -0 and +0 are the same position
    uint64_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    h = HashMix(h, bits);
  }
  return h;
}

}  // namespace

Eigen::Vector3d TriangleMesh::FaceNormal(int f) const {
  const Eigen::Vector3i& t = faces[f];
  Eigen::Vector3d n = (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

double TriangleMesh::FaceArea(int f) const {
  const Eigen::Vector3i& t = faces[f];
  return 0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
}

BoundingBox ComputeBoundingBox(const std::vector<Eigen::Vector3d>& points) {
  BoundingBox box;
  if (points.empty()) return box;
  box.min = box.max = points.front();
  for (const Eigen::Vector3d& p : points) {
    box.min = box.min.cwiseMin(p);
    box.max = box.max.cwiseMax(p);
  }
  return box;
}

CleanupReport WeldAndDropDegenerate(TriangleMesh& mesh, double min_area_m2) {
  CleanupReport report;
  FlatIdSet welded_ids(mesh.vertices.size());
  std::vector<int> remap(mesh.vertices.size());
  std::vector<Eigen::Vector3d> welded;
  welded.reserve(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& v = mesh.vertices[i];
    const int candidate = static_cast<int>(welded.size());
    const int id = welded_ids.FindOrInsert(HashPosition(v), candidate, [&](int other) {
      const Eigen::Vector3d& w = welded[other];
      return w.x() == v.x() && w.y() == v.y() && w.z() == v.z();
    });
    if (id == candidate) welded.push_back(v);
    remap[i] = id;
  }
  report.merged_vertices = static_cast<int>(mesh.vertices.size() - welded.size());
  mesh.vertices = std::move(welded);

  std::vector<Eigen::Vector3i> candidates;
  candidates.reserve(mesh.faces.size());
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3i g(remap[f[0]], remap[f[1]], remap[f[2]]);
    if (g[0] == g[1] || g[1] == g[2] || g[0] == g[2]) {
      ++report.dropped_degenerate_faces;
      continue;
    }
    const Eigen::Vector3d& a = mesh.vertices[g[0]];
    const double area2 = (mesh.vertices[g[1]] - a).cross(mesh.vertices[g[2]] - a).norm();
    if (0.5 * area2 <= min_area_m2) {
      ++report.dropped_degenerate_faces;
      continue;
    }
    candidates.push_back(g);
  }
  // Faces over the same three vertices, whatever their order, are duplicates: the first one
  // is kept. Grouped by their lowest vertex, then sorted within each (small) group.
  auto sorted_corners = [&](int i) {
    std::array<int, 3> c = {candidates[i][0], candidates[i][1], candidates[i][2]};
    std::sort(c.begin(), c.end());
    return c;
  };
  KeyedRows by_lowest(
      static_cast<int>(mesh.vertices.size()), candidates.size(),
      [&](size_t i) { return candidates[i].minCoeff(); },
      [](size_t i) { return static_cast<int>(i); });
  std::vector<bool> duplicate(candidates.size(), false);
  for (int v = 0; v < by_lowest.num_keys(); ++v) {
    if (by_lowest.end(v) - by_lowest.begin(v) < 2) continue;
    std::sort(by_lowest.begin(v), by_lowest.end(v), [&](int x, int y) {
      const auto cx = sorted_corners(x), cy = sorted_corners(y);
      return cx != cy ? cx < cy : x < y;
    });
    for (const int* f = by_lowest.begin(v) + 1; f != by_lowest.end(v); ++f) {
      if (sorted_corners(*f) == sorted_corners(*(f - 1))) duplicate[*f] = true;
    }
  }
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(candidates.size());
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (duplicate[i]) {
      ++report.dropped_duplicate_faces;
    } else {
      kept.push_back(candidates[i]);
    }
  }
  mesh.faces = std::move(kept);

  // Vertices no face uses (stray points, corners of dropped faces) would distort the hull.
  std::vector<int> compact(mesh.vertices.size(), -1);
  std::vector<Eigen::Vector3d> used;
  used.reserve(mesh.vertices.size());
  for (Eigen::Vector3i& f : mesh.faces) {
    for (int c = 0; c < 3; ++c) {
      int& slot = compact[f[c]];
      if (slot < 0) {
        slot = static_cast<int>(used.size());
        used.push_back(mesh.vertices[f[c]]);
      }
      f[c] = slot;
    }
  }
  report.unused_vertices = static_cast<int>(mesh.vertices.size() - used.size());
  mesh.vertices = std::move(used);
  return report;
}

void AppendMesh(TriangleMesh& mesh, const TriangleMesh& other) {
  const int offset = static_cast<int>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const Eigen::Vector3i& f : other.faces) {
    mesh.faces.push_back(f + Eigen::Vector3i::Constant(offset));
  }
}

}  // namespace afford
