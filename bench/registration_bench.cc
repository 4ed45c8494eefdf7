// Registration cost against mesh size: parse (binary PLY), weld/clean, mass properties, convex
// hull, stable poses and the computed affordance evidence, on one core. Two shapes per size: a
// sphere (every vertex on the hull: the worst case for the hull and the face clustering) and a
// scan-like bumpy lathe (a mug-like surface of revolution with noise: most vertices inside the
// hull, as in real scans).
//
// Usage: registration_bench [--max-faces N] [--repeats R] [--write DIR]
// --write also saves each mesh as DIR/<shape>_<faces>.ply, for bench/server_registration.sh.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>

#include "core/affordance/computed_evidence.h"
#include "core/geometry/convex_hull.h"
#include "core/geometry/mass_properties.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "core/stable_poses/model_analysis.h"
#include "core/stable_poses/stable_poses.h"

namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

afford::TriangleMesh BumpyLathe(int rings, int segments, unsigned seed) {
  std::vector<Eigen::Vector2d> profile = {{0, 0}};
  for (int i = 0; i <= rings; ++i) profile.emplace_back(0.04, 0.1 * i / rings);
  for (int i = rings; i >= 1; --i) profile.emplace_back(0.036, 0.004 + 0.096 * i / rings);
  profile.emplace_back(0, 0.004);
  afford::TriangleMesh mesh = afford::MakeLathe(profile, segments);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.0002);
  for (Eigen::Vector3d& v : mesh.vertices) v += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  return mesh;
}

}  // namespace

int main(int argc, char** argv) {
  size_t max_faces = 1'100'000;
  int repeats = 3;
  std::string write_dir;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--max-faces") max_faces = std::strtoul(argv[i + 1], nullptr, 10);
    if (flag == "--repeats") repeats = std::atoi(argv[i + 1]);
    if (flag == "--write") write_dir = argv[i + 1];
  }
  std::printf(
      "| shape | faces | vertices | hull tris | poses | parse+clean ms | mass ms | hull ms | poses "
      "ms | evidence ms | total ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  struct Case {
    const char* shape;
    afford::TriangleMesh mesh;
  };
  std::vector<Case> cases;
  for (int level : {4, 5, 6, 7, 8}) {
    afford::TriangleMesh sphere = afford::MakeIcosphere(0.1, level);
    if (sphere.faces.size() <= max_faces) cases.push_back({"sphere", std::move(sphere)});
  }
  for (int n : {22, 70, 220, 354}) {
    afford::TriangleMesh lathe = BumpyLathe(n, 2 * n, 1);
    if (lathe.faces.size() <= max_faces) cases.push_back({"scan-like", std::move(lathe)});
  }
  for (const Case& c : cases) {
    const std::string bytes = afford::WritePlyBinary(c.mesh);
    if (!write_dir.empty()) {
      std::ofstream(write_dir + "/" + c.shape + "_" + std::to_string(c.mesh.faces.size()) + ".ply",
                    std::ios::binary)
          << bytes;
    }
    double best[6] = {1e18, 1e18, 1e18, 1e18, 1e18, 1e18};
    size_t hull_tris = 0, poses = 0, vertices = 0;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      afford::MeshImportOptions options;
      options.format = "ply";
      auto imported = afford::ImportMesh(bytes, options);
      const auto t1 = Clock::now();
      const afford::MassProperties mass = afford::ComputeMassProperties(imported->mesh);
      const auto t2 = Clock::now();
      auto hull = afford::ComputeConvexHull(imported->mesh.vertices);
      const auto t3 = Clock::now();
      const afford::StablePoseResult result =
          afford::ComputeStablePoses(*hull, mass.center_of_mass);
      const auto t4 = Clock::now();
      (void)afford::ComputeModelEvidence(imported->mesh, mass.center_of_mass,
                                         afford::ModelPosesOf(result.poses), {});
      const auto t5 = Clock::now();
      const double times[6] = {Ms(t0, t1), Ms(t1, t2), Ms(t2, t3),
                               Ms(t3, t4), Ms(t4, t5), Ms(t0, t5)};
      for (int k = 0; k < 6; ++k) best[k] = std::min(best[k], times[k]);
      hull_tris = hull->mesh.faces.size();
      poses = result.poses.size();
      vertices = imported->mesh.vertices.size();
    }
    std::printf("| %s | %zu | %zu | %zu | %zu | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n",
                c.shape, c.mesh.faces.size(), vertices, hull_tris, poses, best[0], best[1], best[2],
                best[3], best[4], best[5]);
    std::fflush(stdout);
  }
  return 0;
}
