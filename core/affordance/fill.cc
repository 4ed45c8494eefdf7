#include "core/affordance/fill.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace afford {
namespace {

// Akenine-Moeller's separating-axis test of a triangle against an axis-aligned cube centred
// at the origin with half size `h`: the three box axes, the triangle's normal and the nine
// cross products of box axes and triangle edges.
bool TriangleOverlapsCube(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c, double h) {
  const Eigen::Vector3d edges[3] = {b - a, c - b, a - c};
  for (const Eigen::Vector3d& e : edges) {
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Vector3d dir = Eigen::Vector3d(Eigen::Vector3d::Unit(axis)).cross(e);
      const double pa = dir.dot(a), pb = dir.dot(b), pc = dir.dot(c);
      const double r = h * dir.cwiseAbs().sum();
      if (std::min({pa, pb, pc}) > r || std::max({pa, pb, pc}) < -r) return false;
    }
  }
  for (int axis = 0; axis < 3; ++axis) {
    if (std::min({a[axis], b[axis], c[axis]}) > h || std::max({a[axis], b[axis], c[axis]}) < -h)
      return false;
  }
  const Eigen::Vector3d normal = edges[0].cross(edges[1]);
  return std::abs(normal.dot(a)) <= h * normal.cwiseAbs().sum();
}

}  // namespace

VoxelGrid::VoxelGrid(const std::vector<Eigen::Vector3d>& vertices, double voxel_m)
    : voxel_m_(voxel_m) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(0), hi = Eigen::Vector3d::Constant(0);
  if (!vertices.empty()) lo = hi = vertices.front();
  for (const Eigen::Vector3d& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  origin_ = Eigen::Vector3d(lo.x() - voxel_m, lo.y() - voxel_m, 0);
  nx_ = static_cast<int>(std::ceil((hi.x() - lo.x()) / voxel_m)) + 2;
  ny_ = static_cast<int>(std::ceil((hi.y() - lo.y()) / voxel_m)) + 2;
  nz_ = std::max(1, static_cast<int>(std::ceil(std::max(hi.z(), 0.0) / voxel_m))) + 1;
  wall_.assign(static_cast<size_t>(size()), 0);
}

Eigen::Vector3d VoxelGrid::Centre(int x, int y, int z) const {
  return origin_ + voxel_m_ * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5);
}

void VoxelGrid::AddTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                            const Eigen::Vector3d& c) {
  const Eigen::Vector3d lo = (a.cwiseMin(b).cwiseMin(c) - origin_) / voxel_m_;
  const Eigen::Vector3d hi = (a.cwiseMax(b).cwiseMax(c) - origin_) / voxel_m_;
  const int dims[3] = {nx_, ny_, nz_};
  int from[3], to[3];
  for (int i = 0; i < 3; ++i) {
    from[i] = std::clamp(static_cast<int>(std::floor(lo[i])), 0, dims[i] - 1);
    to[i] = std::clamp(static_cast<int>(std::floor(hi[i])), 0, dims[i] - 1);
  }
  if (from[0] == to[0] && from[1] == to[1] && from[2] == to[2]) {
    wall_[Index(from[0], from[1], from[2])] = 1;  // a small triangle inside one voxel
    return;
  }
  // A hair more than half a voxel: a triangle lying exactly on a voxel face marks both sides.
  const double half = 0.5 * voxel_m_ * (1 + 1e-9);
  for (int z = from[2]; z <= to[2]; ++z) {
    for (int y = from[1]; y <= to[1]; ++y) {
      for (int x = from[0]; x <= to[0]; ++x) {
        uint8_t& cell = wall_[Index(x, y, z)];
        if (cell) continue;
        const Eigen::Vector3d centre = Centre(x, y, z);
        if (TriangleOverlapsCube(a - centre, b - centre, c - centre, half)) cell = 1;
      }
    }
  }
}

void VoxelGrid::AddMesh(const std::vector<Eigen::Vector3d>& vertices,
                        const std::vector<Eigen::Vector3i>& faces) {
  for (const Eigen::Vector3i& f : faces)
    AddTriangle(vertices[f[0]], vertices[f[1]], vertices[f[2]]);
}

std::vector<uint8_t> VoxelGrid::GrownWall(double radius_m) const {
  const double rho = radius_m / voxel_m_;
  std::vector<uint8_t> grown = wall_;
  if (rho >= 1) {
    // Squared distance (in voxels) to the nearest wall voxel, exact, in three separable passes
    // (Felzenszwalb and Huttenlocher's lower envelope of parabolas along each axis).
    const double kFar = 1e18;
    std::vector<double> d(wall_.size());
    for (size_t i = 0; i < wall_.size(); ++i) d[i] = wall_[i] ? 0 : kFar;
    const int dims[3] = {nx_, ny_, nz_};
    const int strides[3] = {1, nx_, nx_ * ny_};
    const int longest = std::max({nx_, ny_, nz_});
    std::vector<double> f(longest), out(longest), z(longest + 1);
    std::vector<int> v(longest);
    for (int axis = 0; axis < 3; ++axis) {
      const int n = dims[axis], stride = strides[axis];
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      for (int ib = 0; ib < dims[b]; ++ib) {
        for (int ia = 0; ia < dims[a]; ++ia) {
          const int base = ia * strides[a] + ib * strides[b];
          for (int q = 0; q < n; ++q) f[q] = d[base + q * stride];
          int k = 0;
          v[0] = 0;
          z[0] = -kFar;
          z[1] = kFar;
          for (int q = 1; q < n; ++q) {
            double s;
            while (true) {
              s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k]);
              if (s > z[k] || k == 0) break;
              --k;
            }
            if (s <= z[k]) {  // k == 0 and the new parabola lies below everywhere
              v[0] = q;
              z[1] = kFar;
              continue;
            }
            ++k;
            v[k] = q;
            z[k] = s;
            z[k + 1] = kFar;
          }
          k = 0;
          for (int q = 0; q < n; ++q) {
            while (z[k + 1] < q) ++k;
            out[q] = (q - v[k]) * (q - v[k]) + f[v[k]];
          }
          for (int q = 0; q < n; ++q) d[base + q * stride] = out[q];
        }
      }
    }
    for (size_t i = 0; i < grown.size(); ++i) grown[i] = d[i] <= rho * rho;
  }
  // The table: a ball's centre stays at least its radius above it.
  for (int z = 0; z < nz_ && (z + 0.5) * voxel_m_ < radius_m; ++z) {
    std::fill(grown.begin() + Index(0, 0, z), grown.begin() + Index(0, 0, z + 1), 1);
  }
  return grown;
}

PourResult Pour(const VoxelGrid& grid, const std::vector<uint8_t>& blocked, int min_depth_voxels) {
  const int nx = grid.nx(), ny = grid.ny(), nz = grid.nz();
  PourResult out;
  out.spill_level.assign(static_cast<size_t>(grid.size()), -1);
  std::vector<std::vector<int>> buckets(static_cast<size_t>(nz));
  auto seed = [&](int x, int y, int z) {
    const int i = grid.Index(x, y, z);
    if (blocked[i] || out.spill_level[i] >= 0) return;
    out.spill_level[i] = static_cast<int16_t>(z);
    buckets[z].push_back(i);
  };
  for (int z = 0; z < nz; ++z) {
    for (int x = 0; x < nx; ++x) {
      seed(x, 0, z);
      seed(x, ny - 1, z);
    }
    for (int y = 0; y < ny; ++y) {
      seed(0, y, z);
      seed(nx - 1, y, z);
    }
  }
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) seed(x, y, nz - 1);
  }
  // Height order: a voxel is first reached from the lowest level it can spill at.
  const int steps[6] = {1, -1, nx, -nx, nx * ny, -nx * ny};
  for (int level = 0; level < nz; ++level) {
    std::vector<int>& bucket = buckets[level];
    for (size_t k = 0; k < bucket.size(); ++k) {
      const int i = bucket[k];
      const int x = i % nx, y = (i / nx) % ny, z = i / (nx * ny);
      for (int s = 0; s < 6; ++s) {
        if ((s == 0 && x == nx - 1) || (s == 1 && x == 0) || (s == 2 && y == ny - 1) ||
            (s == 3 && y == 0) || (s == 4 && z == nz - 1) || (s == 5 && z == 0))
          continue;
        const int j = i + steps[s];
        if (blocked[j] || out.spill_level[j] >= 0) continue;
        const int zj = z + (s == 4) - (s == 5);
        const int lj = std::max(level, zj);
        out.spill_level[j] = static_cast<int16_t>(lj);
        buckets[lj].push_back(j);
      }
    }
    std::vector<int>().swap(bucket);
  }
  auto held = [&](int i, int z) {
    return out.spill_level[i] >= 0 && out.spill_level[i] - z >= min_depth_voxels;
  };
  // Per column, the lowest blocked voxel above each height: scanning down from the top.
  std::vector<uint8_t> sky(static_cast<size_t>(nx * ny), 1);  // nothing blocked above so far
  for (int z = nz - 1; z >= 0; --z) {
    for (int y = 0; y < ny; ++y) {
      for (int x = 0; x < nx; ++x) {
        const int i = grid.Index(x, y, z);
        uint8_t& open = sky[y * nx + x];
        if (blocked[i]) {
          open = 0;
          continue;
        }
        if (!held(i, z)) continue;
        ++out.held_voxels;
        out.max_depth_voxels = std::max(out.max_depth_voxels, out.spill_level[i] - z);
        if (z + 1 >= nz || !held(grid.Index(x, y, z + 1), z + 1)) {
          ++out.surface_voxels;
          out.open_surface_voxels += open;
        }
      }
    }
  }
  return out;
}

}  // namespace afford
