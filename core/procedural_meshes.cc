#include "core/procedural_meshes.h"

#include <cmath>
#include <map>

#include <Eigen/Geometry>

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
  mesh.vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                   {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  mesh.faces = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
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

namespace {

// A mesh built from parts, each with one label.
struct LabelledMesh {
  TriangleMesh mesh;
  std::vector<PartLabel> labels;

  void Add(const TriangleMesh& part, PartLabel label) {
    AppendMesh(mesh, part);
    labels.resize(mesh.vertices.size(), label);
  }
};

LabelledMesh MakeMug() {
  const double r = 0.04, h = 0.095, wall = 0.004;
  const TriangleMesh body = MakeLathe(
      {{0, 0}, {r, 0}, {r, h}, {r - wall, h}, {r - wall, wall}, {0, wall}}, 48);
  LabelledMesh mug;
  mug.Add(body, PartLabel::kWrapGrasp);
  // Inside: the inner wall and the floor.
  for (size_t v = 0; v < body.vertices.size(); ++v) {
    const Eigen::Vector3d& p = body.vertices[v];
    if (std::hypot(p.x(), p.y()) < r - wall / 2 && p.z() > wall / 2) {
      mug.labels[v] = PartLabel::kContain;
    }
  }
  // Handle: a torus standing in the x-z plane, overlapping the wall.
  TriangleMesh handle = MakeTorus(0.028, 0.006, 32, 12);
  TransformMesh(handle, Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                Eigen::Vector3d(r + 0.012, 0, h / 2));
  mug.Add(handle, PartLabel::kGrasp);
  return mug;
}

TriangleMesh MakeBowl() {
  std::vector<Eigen::Vector2d> profile = {{0, 0}};
  const int steps = 12;
  // Outer wall from the foot up to the rim, then the inner wall back down.
  for (int i = 0; i <= steps; ++i) {
    const double a = 0.5 * M_PI * i / steps;
    profile.emplace_back(0.035 + 0.045 * std::sin(a), 0.06 * (1 - std::cos(a)));
  }
  for (int i = steps; i >= 0; --i) {
    const double a = 0.5 * M_PI * i / steps;
    profile.emplace_back(0.03 + 0.045 * std::sin(a), 0.005 + 0.055 * (1 - std::cos(a)));
  }
  profile.emplace_back(0, 0.005);
  return MakeLathe(profile, 48);
}

TriangleMesh MakeBottle() {
  return MakeLathe({{0, 0}, {0.035, 0}, {0.035, 0.17}, {0.015, 0.21}, {0.013, 0.25}, {0, 0.25}}, 40);
}

TriangleMesh MakeChair() {
  TriangleMesh mesh = MakeBox({-0.22, -0.22, 0.42}, {0.22, 0.22, 0.46});  // seat
  for (double x : {-0.2, 0.18}) {
    for (double y : {-0.2, 0.18}) {
      AppendMesh(mesh, MakeBox({x, y, 0}, {x + 0.02, y + 0.02, 0.42}));
    }
  }
  // Back rest, sunk into the seat so that no edge of the two boxes coincides.
  AppendMesh(mesh, MakeBox({-0.215, 0.18, 0.45}, {0.215, 0.215, 0.9}));
  return mesh;
}

TriangleMesh MakeStool() {
  TriangleMesh mesh = MakeLathe({{0, 0.42}, {0.17, 0.42}, {0.17, 0.45}, {0, 0.45}}, 40);
  for (int i = 0; i < 4; ++i) {
    const double a = M_PI / 4 + i * M_PI / 2;
    const double x = 0.12 * std::cos(a), y = 0.12 * std::sin(a);
    AppendMesh(mesh, MakeBox({x - 0.015, y - 0.015, 0}, {x + 0.015, y + 0.015, 0.42}));
  }
  return mesh;
}

TriangleMesh MakeTable() {
  TriangleMesh mesh = MakeBox({-0.6, -0.4, 0.71}, {0.6, 0.4, 0.75});
  for (double x : {-0.57, 0.52}) {
    for (double y : {-0.37, 0.32}) {
      AppendMesh(mesh, MakeBox({x, y, 0}, {x + 0.05, y + 0.05, 0.71}));
    }
  }
  return mesh;
}

}  // namespace

namespace {

// A box lying along +X from x0 to x1, centred on y = 0, from z0 to z1.
TriangleMesh Bar(double x0, double x1, double half_width, double z0, double z1) {
  return MakeBox({x0, -half_width, z0}, {x1, half_width, z1});
}

// A cylinder of `radius` lying along +X from x0 to x1, its axis at height `axis_z`.
TriangleMesh RoundBar(double x0, double x1, double radius, double axis_z) {
  TriangleMesh bar = MakeCylinder(radius, x1 - x0, 24);
  TransformMesh(bar, Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                Eigen::Vector3d(x0, 0, axis_z));
  return bar;
}

LabelledMesh MakeHammer() {
  LabelledMesh hammer;
  hammer.Add(RoundBar(0.0, 0.26, 0.012, 0.016), PartLabel::kGrasp);
  hammer.Add(Bar(0.25, 0.285, 0.055, 0.0, 0.032), PartLabel::kPound);
  return hammer;
}

LabelledMesh MakeKnife() {
  LabelledMesh knife;
  knife.Add(Bar(0.0, 0.11, 0.011, 0.0, 0.022), PartLabel::kGrasp);
  knife.Add(Bar(0.105, 0.29, 0.014, 0.009, 0.012), PartLabel::kCut);
  return knife;
}

LabelledMesh MakeSpoon() {
  LabelledMesh spoon;
  spoon.Add(Bar(0.0, 0.14, 0.007, 0.0, 0.005), PartLabel::kGrasp);
  // The bowl: a shallow dish, stretched along the handle.
  TriangleMesh bowl = MakeLathe({{0, 0}, {0.012, 0.001}, {0.02, 0.006}, {0.022, 0.017},
                                 {0.019, 0.017}, {0.017, 0.008}, {0.01, 0.0035}, {0, 0.0025}},
                                32);
  for (Eigen::Vector3d& v : bowl.vertices) v.x() = 1.5 * v.x() + 0.165;
  spoon.Add(bowl, PartLabel::kScoop);
  return spoon;
}

LabelledMesh MakeSpatula() {
  LabelledMesh spatula;
  spatula.Add(Bar(0.0, 0.16, 0.012, 0.0, 0.02), PartLabel::kGrasp);
  spatula.Add(Bar(0.155, 0.27, 0.04, 0.004, 0.007), PartLabel::kSupport);
  return spatula;
}

std::vector<PartLabel> LabelEachVertex(const TriangleMesh& mesh,
                                       PartLabel (*rule)(const Eigen::Vector3d&)) {
  std::vector<PartLabel> labels;
  for (const Eigen::Vector3d& v : mesh.vertices) labels.push_back(rule(v));
  return labels;
}

}  // namespace

std::vector<DemoModel> MakeDemoModels() {
  std::vector<DemoModel> models;
  models.push_back({"box", "box", MakeBox({-0.1, -0.075, 0}, {0.1, 0.075, 0.1}), {}});
  TriangleMesh can = MakeCylinder(0.033, 0.12, 40);
  const std::vector<PartLabel> can_labels(can.vertices.size(), PartLabel::kWrapGrasp);
  models.push_back({"can", "can", can, can_labels});
  TriangleMesh ball = MakeIcosphere(0.11, 3);
  TransformMesh(ball, Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.11));
  models.push_back({"ball", "ball", ball, {}});
  LabelledMesh mug = MakeMug();
  models.push_back({"mug", "mug", std::move(mug.mesh), std::move(mug.labels)});
  TriangleMesh bowl = MakeBowl();
  // Inner wall: below the outer wall's profile at the same radius.
  std::vector<PartLabel> bowl_labels = LabelEachVertex(bowl, [](const Eigen::Vector3d& v) {
    const double radius = std::hypot(v.x(), v.y());
    if (radius < 0.034) return v.z() > 0.003 ? PartLabel::kContain : PartLabel::kWrapGrasp;
    const double a = std::asin(std::clamp((radius - 0.035) / 0.045, 0.0, 1.0));
    const double outer_z = 0.06 * (1 - std::cos(a));
    return v.z() > outer_z + 0.002 ? PartLabel::kContain : PartLabel::kWrapGrasp;
  });
  models.push_back({"bowl", "bowl", bowl, bowl_labels});
  TriangleMesh bottle = MakeBottle();
  std::vector<PartLabel> bottle_labels = LabelEachVertex(bottle, [](const Eigen::Vector3d& v) {
    return v.z() > 0.2 ? PartLabel::kGrasp : PartLabel::kWrapGrasp;
  });
  models.push_back({"bottle", "bottle", bottle, bottle_labels});
  models.push_back({"chair", "chair", MakeChair(), {}});
  models.push_back({"stool", "stool", MakeStool(), {}});
  models.push_back({"table", "table", MakeTable(), {}});
  for (auto [name, make] : {std::pair{"hammer", &MakeHammer}, std::pair{"knife", &MakeKnife},
                            std::pair{"spoon", &MakeSpoon}, std::pair{"spatula", &MakeSpatula}}) {
    LabelledMesh tool = make();
    models.push_back({name, "tool", std::move(tool.mesh), std::move(tool.labels)});
  }
  return models;
}

}  // namespace afford
