#pragma once
// Area-weighted random points on a mesh surface, with the normal of the triangle each point
// came from. Deterministic for a given mesh, count and seed on every platform (the generator
// and its conversion to doubles are spelled out, not left to std:: distributions).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/geometry/mesh.h"

namespace afford {

struct SurfaceSamples {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;  // unit; orientation as the mesh winds the face
};

// `count` points; empty when the mesh has no area.
SurfaceSamples SampleSurface(const TriangleMesh& mesh, int count, uint64_t seed);

// A small deterministic generator (splitmix64) for reproducible sampling.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

 private:
  uint64_t state_;
};

}  // namespace afford
