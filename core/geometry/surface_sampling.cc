#include "core/geometry/surface_sampling.h"

#include <algorithm>
#include <cmath>

namespace afford {

SurfaceSamples SampleSurface(const TriangleMesh& mesh, int count, uint64_t seed) {
  SurfaceSamples out;
  std::vector<double> cumulative_area(mesh.faces.size());
  double total = 0;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    total += mesh.FaceArea(static_cast<int>(f));
    cumulative_area[f] = total;
  }
  if (total <= 0 || count <= 0) return out;
  out.points.reserve(count);
  out.normals.reserve(count);
  SplitMix64 rng(seed);
  for (int i = 0; i < count; ++i) {
    const double pick = rng.Uniform() * total;
    const size_t f =
        std::min<size_t>(std::upper_bound(cumulative_area.begin(), cumulative_area.end(), pick) -
                             cumulative_area.begin(),
                         mesh.faces.size() - 1);
    const Eigen::Vector3i& face = mesh.faces[f];
    // Uniform on the triangle: the square-root warp of two uniforms.
    const double r1 = std::sqrt(rng.Uniform());
    const double r2 = rng.Uniform();
    const Eigen::Vector3d& a = mesh.vertices[face[0]];
    const Eigen::Vector3d& b = mesh.vertices[face[1]];
    const Eigen::Vector3d& c = mesh.vertices[face[2]];
    out.points.push_back((1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c);
    out.normals.push_back(mesh.FaceNormal(static_cast<int>(f)));
  }
  return out;
}

}  // namespace afford
