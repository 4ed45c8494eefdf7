#pragma once
// Pouring into a mesh that rests on a table: what stays inside. The mesh, already in a stable
// pose's table frame (support plane z = 0, up +Z), is voxelised conservatively (every voxel a
// triangle touches is wall), so open and non-watertight surfaces hold as long as their gaps
// are smaller than a voxel. The table closes the grid from below; the other five sides are
// open air.
//
// Poured from above, water (or the centre of a small ball) at a voxel stays when every way
// out of the grid has to climb: its spill level is the lowest height it must rise to on the
// best way out (a minimax path, found by a priority flood from the open sides in height
// order). A voxel held by the table and the walls with no way out at all (inside a closed
// box, under an upturned cup) cannot be reached from above and holds nothing.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/geometry/mesh.h"

namespace afford {

// A box of voxels over the resting mesh, one voxel of air on each side and above.
class VoxelGrid {
 public:
  // `voxel_m` > 0. The grid spans the vertices' x/y range and z from 0 to their top.
  VoxelGrid(const std::vector<Eigen::Vector3d>& vertices, double voxel_m);

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int nz() const { return nz_; }
  double voxel_m() const { return voxel_m_; }
  // Centre of voxel (x, y, z) in the table frame.
  Eigen::Vector3d Centre(int x, int y, int z) const;
  int Index(int x, int y, int z) const { return (z * ny_ + y) * nx_ + x; }
  int size() const { return nx_ * ny_ * nz_; }

  // Marks as wall every voxel that triangle (a, b, c) overlaps (separating-axis test).
  void AddTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);
  void AddMesh(const std::vector<Eigen::Vector3d>& vertices,
               const std::vector<Eigen::Vector3i>& faces);

  const std::vector<uint8_t>& wall() const { return wall_; }

  // Wall grown by a ball of `radius_m`, the table raised by it too: where the centre of a ball
  // of that radius cannot be.
  std::vector<uint8_t> GrownWall(double radius_m) const;

 private:
  int nx_ = 0, ny_ = 0, nz_ = 0;
  double voxel_m_ = 0;
  Eigen::Vector3d origin_;  // corner of voxel (0, 0, 0)
  std::vector<uint8_t> wall_;
};

// What the priority flood found: per voxel the spill level (z index of the lowest layer it
// must climb to on its way out, at least its own), or -1 for wall and for air with no way out.
struct PourResult {
  std::vector<int16_t> spill_level;
  int held_voxels = 0;       // air below its spill level
  int max_depth_voxels = 0;  // deepest held column: spill level minus z
  int surface_voxels = 0;    // held voxels with no held voxel above: the free surface
  // Free-surface voxels with open air straight above them: where it can be poured in. A
  // cavity that holds but opens sideways (a jar on its side) cannot be filled from above.
  int open_surface_voxels = 0;
};

// Pours into `blocked` (one byte per voxel of `grid`, non-zero where nothing can be).
// A voxel counts as held when it lies at least `min_depth_voxels` below its spill level.
PourResult Pour(const VoxelGrid& grid, const std::vector<uint8_t>& blocked, int min_depth_voxels);

}  // namespace afford
