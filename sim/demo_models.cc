#include "sim/demo_models.h"

#include <Eigen/Geometry>
#include <cmath>

#include "core/geometry/primitives.h"

namespace afford {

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
  const TriangleMesh body =
      MakeLathe({{0, 0}, {r, 0}, {r, h}, {r - wall, h}, {r - wall, wall}, {0, wall}}, 48);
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
  return MakeLathe({{0, 0}, {0.035, 0}, {0.035, 0.17}, {0.015, 0.21}, {0.013, 0.25}, {0, 0.25}},
                   40);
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
  TriangleMesh bowl = MakeLathe({{0, 0},
                                 {0.012, 0.001},
                                 {0.02, 0.006},
                                 {0.022, 0.017},
                                 {0.019, 0.017},
                                 {0.017, 0.008},
                                 {0.01, 0.0035},
                                 {0, 0.0025}},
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
