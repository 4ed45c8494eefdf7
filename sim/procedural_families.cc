#include "sim/procedural_families.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/geometry/primitives.h"
#include "core/geometry/surface_sampling.h"

namespace afford {
namespace {

using Rules = std::array<std::vector<std::string>, 6>;

// Rules in core order: rollable, containment, liquid, unstable, stackable-onto, sittable.
Rules Label(std::vector<std::string> rollable, std::vector<std::string> containment,
            std::vector<std::string> liquid, std::vector<std::string> stackable,
            std::vector<std::string> sittable) {
  return {std::move(rollable), std::move(containment), std::move(liquid),
          {"computed"},        std::move(stackable),   std::move(sittable)};
}

const std::vector<std::string> kNever = {"never"};

class Draw {
 public:
  explicit Draw(uint64_t seed) : rng_(seed) {}
  double operator()(double lo, double hi) { return lo + (hi - lo) * rng_.Uniform(); }

 private:
  SplitMix64 rng_;
};

// An open vessel turned about +Z: outer radius from `bottom_r` to `top_r` over `height`, walls
// and floor `wall` thick.
TriangleMesh Vessel(double bottom_r, double top_r, double height, double wall, int segments) {
  return MakeLathe({{0, 0},
                    {bottom_r, 0},
                    {top_r, height},
                    {top_r - wall, height},
                    {bottom_r - wall, wall},
                    {0, wall}},
                   segments);
}

TriangleMesh Legs(double half_x, double half_y, double height, double leg) {
  TriangleMesh legs;
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      const Eigen::Vector3d c(sx * (half_x - leg), sy * (half_y - leg), 0);
      AppendMesh(legs, MakeBox(c - Eigen::Vector3d(leg / 2, leg / 2, 0),
                               c + Eigen::Vector3d(leg / 2, leg / 2, height)));
    }
  }
  return legs;
}

// A slab on four legs: a table, stool or bench; `back` adds a backrest (a chair).
TriangleMesh Furniture(double width, double depth, double height, double slab, double leg,
                       double back) {
  TriangleMesh m = MakeBox({-width / 2, -depth / 2, height - slab}, {width / 2, depth / 2, height});
  AppendMesh(m, Legs(width / 2, depth / 2, height - slab, leg));
  if (back > 0) {
    AppendMesh(
        m, MakeBox({-width / 2, depth / 2 - slab, height}, {width / 2, depth / 2, height + back}));
  }
  return m;
}

ProceduralModel Make(const std::string& family, Draw& d) {
  ProceduralModel m;
  m.category = family;
  if (family == "cup") {
    const double r = d(0.03, 0.05);
    m.mesh = Vessel(r * d(0.75, 1.0), r, d(0.06, 0.12), d(0.002, 0.004), 40);
    m.rules = Label({"side"}, {"upright"}, {"upright"}, {"upside_down"}, kNever);
  } else if (family == "mug") {
    const double r = d(0.035, 0.05), h = d(0.08, 0.12);
    m.mesh = Vessel(r, r, h, d(0.003, 0.005), 40);
    // A square C of bars from the wall: the handle.
    const double reach = d(0.02, 0.035), bar = d(0.006, 0.01), z0 = h * 0.2, z1 = h * 0.8;
    const double x0 = r - 0.001;
    AppendMesh(m.mesh, MakeBox({x0, -bar / 2, z0}, {x0 + reach, bar / 2, z0 + bar}));
    AppendMesh(m.mesh, MakeBox({x0, -bar / 2, z1 - bar}, {x0 + reach, bar / 2, z1}));
    AppendMesh(m.mesh, MakeBox({x0 + reach - bar, -bar / 2, z0}, {x0 + reach, bar / 2, z1}));
    m.rules = Label(kNever, {"upright"}, {"upright"}, {"upside_down"}, kNever);
  } else if (family == "bowl") {
    const double r = d(0.07, 0.14), h = r * d(0.35, 0.6), foot = r * d(0.35, 0.5);
    const double wall = d(0.003, 0.006);
    std::vector<Eigen::Vector2d> profile = {{0, 0}, {foot, 0}};
    for (int i = 1; i <= 6; ++i) {  // outer wall: a quarter ellipse from the foot to the rim
      const double t = i / 6.0 * M_PI / 2;
      profile.emplace_back(foot + (r - foot) * std::sin(t), h * (1 - std::cos(t)));
    }
    for (int i = 6; i >= 1; --i) {
      const double t = i / 6.0 * M_PI / 2;
      profile.emplace_back(foot - wall + (r - foot) * std::sin(t),
                           wall + (h - wall) * (1 - std::cos(t)));
    }
    profile.emplace_back(0, wall);
    m.mesh = MakeLathe(profile, 48);
    m.rules = Label(kNever, {"upright"}, {"upright"}, {"upside_down"}, kNever);
  } else if (family == "glass") {
    const double r = d(0.028, 0.04);
    m.mesh = Vessel(r * d(0.85, 1.0), r, d(0.10, 0.16), d(0.0015, 0.003), 40);
    m.rules = Label({"side"}, {"upright"}, {"upright"}, {"upside_down"}, kNever);
  } else if (family == "bottle") {
    const double r = d(0.03, 0.05), body = d(0.12, 0.22), neck_r = d(0.009, 0.013);
    const double wall = 0.002, shoulder = d(0.02, 0.04), neck = d(0.03, 0.06);
    m.mesh = MakeLathe({{0, 0},
                        {r, 0},
                        {r, body},
                        {neck_r, body + shoulder},
                        {neck_r, body + shoulder + neck},
                        {neck_r - wall, body + shoulder + neck},
                        {neck_r - wall, body + shoulder},
                        {r - wall, body},
                        {r - wall, wall},
                        {0, wall}},
                       40);
    m.rules = Label({"side"}, kNever, {"upright"}, kNever, kNever);
  } else if (family == "can") {
    m.mesh = MakeCylinder(d(0.03, 0.055), d(0.08, 0.16), 40);
    m.rules = Label({"side"}, kNever, kNever, {"upright", "upside_down"}, kNever);
  } else if (family == "box") {
    const Eigen::Vector3d half(d(0.04, 0.12), d(0.04, 0.12), d(0.03, 0.1));
    m.mesh =
        MakeBox(-half + Eigen::Vector3d(0, 0, half.z()), half + Eigen::Vector3d(0, 0, half.z()));
    m.rules = Label(kNever, kNever, kNever, {"any"}, kNever);
  } else if (family == "ball") {
    const double r = d(0.03, 0.15);
    m.mesh = MakeIcosphere(r, 2);
    for (Eigen::Vector3d& v : m.mesh.vertices) v.z() += r;
    m.rules = Label({"any"}, kNever, kNever, kNever, kNever);
  } else if (family == "chair") {
    const double w = d(0.4, 0.5);
    m.mesh = Furniture(w, w * d(0.9, 1.1), d(0.42, 0.48), 0.03, d(0.03, 0.04), d(0.35, 0.5));
    m.rules = Label(kNever, kNever, kNever, {"upright"}, {"upright"});
  } else if (family == "stool") {
    const double w = d(0.3, 0.42);
    m.mesh = Furniture(w, w, d(0.42, 0.62), 0.03, d(0.03, 0.04), 0);
    m.rules = Label(kNever, kNever, kNever, {"upright"}, {"upright"});
  } else if (family == "table") {
    m.mesh = Furniture(d(0.8, 1.8), d(0.6, 1.0), d(0.72, 0.78), 0.03, d(0.04, 0.06), 0);
    m.rules = Label(kNever, kNever, kNever, {"upright"}, kNever);
  } else if (family == "bench") {
    m.mesh = Furniture(d(1.0, 1.8), d(0.3, 0.45), d(0.4, 0.48), 0.04, d(0.04, 0.06), 0);
    m.rules = Label(kNever, kNever, kNever, {"upright"}, {"upright"});
  }
  return m;
}

}  // namespace

const std::vector<std::string>& ProceduralFamilies() {
  static const std::vector<std::string> kFamilies = {"cup",    "mug",   "bowl",  "glass",
                                                     "bottle", "can",   "box",   "ball",
                                                     "chair",  "stool", "table", "bench"};
  return kFamilies;
}

std::vector<ProceduralModel> MakeProceduralFamily(const std::string& family, int count,
                                                  uint64_t seed) {
  std::vector<ProceduralModel> out;
  const auto& families = ProceduralFamilies();
  if (std::find(families.begin(), families.end(), family) == families.end()) return out;
  uint64_t family_hash = 1469598103934665603ULL;  // FNV-1a: the same on every platform
  for (char c : family) family_hash = (family_hash ^ static_cast<uint8_t>(c)) * 1099511628211ULL;
  Draw draw(seed * 0x9e3779b97f4a7c15ULL + family_hash);
  for (int i = 0; i < count; ++i) {
    ProceduralModel m = Make(family, draw);
    m.name = family + "_" + std::to_string(i);
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace afford
