#include "core/affordance/computed_evidence.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/geometry/convex_hull.h"
#include "core/geometry/mass_properties.h"
#include "core/geometry/primitives.h"
#include "core/stable_poses/stable_poses.h"
#include "sim/procedural_families.h"

namespace afford {
namespace {

using ::testing::DoubleNear;
using ::testing::Gt;
using ::testing::HasSubstr;
using ::testing::Lt;

double P(const PoseEvidence& e, Affordance a) {
  return e.available_probability[static_cast<int>(a)];
}

void AddQuad(TriangleMesh& m, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
             const Eigen::Vector3d& c, const Eigen::Vector3d& d) {
  const int i = static_cast<int>(m.vertices.size());
  m.vertices.insert(m.vertices.end(), {a, b, c, d});
  m.faces.emplace_back(i, i + 1, i + 2);
  m.faces.emplace_back(i, i + 2, i + 3);
}

// A box of single-sheet walls with its bottom at `lift` (on four corner posts when above 0),
// open at the top; its bottom is a grid of cells, every other one left out when `hole_cells`
// (a colander).
TriangleMesh OpenBox(double w, double h, bool hole_cells = false, int cells = 8, double lift = 0) {
  TriangleMesh m;
  const double s = w / 2, z0 = lift, z1 = lift + h;
  AddQuad(m, {-s, -s, z0}, {s, -s, z0}, {s, -s, z1}, {-s, -s, z1});
  AddQuad(m, {s, -s, z0}, {s, s, z0}, {s, s, z1}, {s, -s, z1});
  AddQuad(m, {s, s, z0}, {-s, s, z0}, {-s, s, z1}, {s, s, z1});
  AddQuad(m, {-s, s, z0}, {-s, -s, z0}, {-s, -s, z1}, {-s, s, z1});
  const double c = w / cells;
  for (int i = 0; i < cells; ++i) {
    for (int j = 0; j < cells; ++j) {
      if (hole_cells && (i + j) % 2 == 1 && i > 0 && j > 0 && i < cells - 1 && j < cells - 1)
        continue;
      const double x = -s + i * c, y = -s + j * c;
      AddQuad(m, {x, y, z0}, {x + c, y, z0}, {x + c, y + c, z0}, {x, y + c, z0});
    }
  }
  if (lift > 0) {
    for (double sx : {-1.0, 1.0}) {
      for (double sy : {-1.0, 1.0}) {
        const Eigen::Vector3d corner(sx * (s - 0.005), sy * (s - 0.005), 0);
        AppendMesh(m, MakeBox(corner - Eigen::Vector3d(0.005, 0.005, 0),
                              corner + Eigen::Vector3d(0.005, 0.005, lift)));
      }
    }
  }
  return m;
}

// The model resting with model direction `up` pointing up: on z = 0, centre of mass over
// the origin (the stable-pose table frame).
Eigen::Matrix4d Resting(const TriangleMesh& mesh, const Eigen::Vector3d& com,
                        const Eigen::Vector3d& up) {
  Eigen::Matrix3d r = Eigen::Quaterniond::FromTwoVectors(up.normalized(), Eigen::Vector3d::UnitZ())
                          .toRotationMatrix();
  if (up.normalized().dot(Eigen::Vector3d::UnitZ()) < -0.999999) {
    r = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  }
  double lowest = 1e9;
  for (const auto& v : mesh.vertices) lowest = std::min(lowest, (r * v).z());
  const Eigen::Vector3d c = r * com;
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = r;
  t.topRightCorner<3, 1>() = Eigen::Vector3d(-c.x(), -c.y(), -lowest);
  return t;
}

struct Model {
  TriangleMesh mesh;
  Eigen::Vector3d com;
  std::vector<Eigen::Vector3d> hull;
};

Model Prepare(TriangleMesh mesh) {
  Model m;
  m.com = ComputeMassProperties(mesh).center_of_mass;
  m.hull = ComputeConvexHull(mesh.vertices)->mesh.vertices;
  m.mesh = std::move(mesh);
  return m;
}

PoseEvidence In(const Model& m, const Eigen::Vector3d& up, const EvidenceOptions& o = {}) {
  return ComputePoseEvidence(m.mesh, m.hull, m.com, Resting(m.mesh, m.com, up), o);
}

TEST(ComputedEvidenceTest, AnOpenBoxHoldsItsInnerVolumeUprightAndNothingUpsideDown) {
  const Model box = Prepare(OpenBox(0.10, 0.08));
  const PoseEvidence upright = In(box, Eigen::Vector3d::UnitZ());
  // Walls take about a voxel (0.10 m / 64) on every side and at the bottom.
  EXPECT_THAT(upright.liquid_volume_m3, DoubleNear(0.10 * 0.10 * 0.08, 0.10 * 0.0008));
  EXPECT_THAT(upright.liquid_depth_m, DoubleNear(0.08, 2 * upright.voxel_m));
  EXPECT_THAT(upright.liquid_opening_m2, DoubleNear(0.01, 0.1 * 0.01));
  EXPECT_THAT(P(upright, Affordance::kLiquidContainment), Gt(0.99));
  EXPECT_THAT(P(upright, Affordance::kContainment), Gt(0.99));

  const PoseEvidence upside_down = In(box, -Eigen::Vector3d::UnitZ());
  EXPECT_EQ(upside_down.liquid_volume_m3, 0);
  EXPECT_EQ(upside_down.contained_volume_m3, 0);
  EXPECT_THAT(P(upside_down, Affordance::kLiquidContainment), Lt(0.01));
  EXPECT_THAT(P(upside_down, Affordance::kContainment), Lt(0.01));
}

TEST(ComputedEvidenceTest, AClosedBoxHoldsNothingAndCarriesALoad) {
  const Model box = Prepare(MakeBox({-0.05, -0.05, 0}, {0.05, 0.05, 0.08}));
  const PoseEvidence e = In(box, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(e.liquid_volume_m3, 0);
  EXPECT_EQ(e.contained_volume_m3, 0);
  EXPECT_THAT(P(e, Affordance::kLiquidContainment), Lt(0.01));
  EXPECT_THAT(P(e, Affordance::kContainment), Lt(0.01));
  EXPECT_THAT(e.flat_top_height_m, DoubleNear(0.08, 1e-9));
  EXPECT_THAT(e.flat_top_diameter_m, DoubleNear(0.10, 2 * e.voxel_m));
  EXPECT_THAT(P(e, Affordance::kStackableOnto), Gt(0.99));
  EXPECT_THAT(P(e, Affordance::kRollable), Lt(0.01));
}

TEST(ComputedEvidenceTest, AGlassHoldsLiquidUprightButNotOnItsSide) {
  // Outer radius 3.5 cm, 3 mm walls, 12 cm tall.
  const Model glass = Prepare(MakeLathe(
      {{0, 0}, {0.035, 0}, {0.035, 0.12}, {0.032, 0.12}, {0.032, 0.003}, {0, 0.003}}, 48));
  const PoseEvidence upright = In(glass, Eigen::Vector3d::UnitZ());
  const double inner = M_PI * 0.032 * 0.032 * 0.117;
  EXPECT_THAT(upright.liquid_volume_m3, DoubleNear(inner, 0.2 * inner));  // a voxel of wall
  EXPECT_THAT(P(upright, Affordance::kLiquidContainment), Gt(0.99));
  EXPECT_THAT(P(upright, Affordance::kContainment), Gt(0.99));
  // The rim is a 3 mm ring, the bottom inside is a cavity: nothing to stack on.
  EXPECT_THAT(P(upright, Affordance::kStackableOnto), Lt(0.01));

  const PoseEvidence side = In(glass, Eigen::Vector3d::UnitX());
  EXPECT_THAT(P(side, Affordance::kLiquidContainment), Lt(0.01));
  EXPECT_THAT(P(side, Affordance::kContainment), Lt(0.01));
  EXPECT_THAT(P(side, Affordance::kRollable), Gt(0.9));
}

TEST(ComputedEvidenceTest, AColanderContainsButHoldsNoLiquid) {
  // 16 cm box on 2 cm posts, bottom cells 1.6 cm across with every other one open: holes a
  // 2 cm ball cannot pass, six voxels wide for water. (On the table itself the table would
  // close the holes.)
  const Model colander = Prepare(OpenBox(0.16, 0.08, /*hole_cells=*/true, 10, 0.02));
  const PoseEvidence e = In(colander, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(e.liquid_volume_m3, 0);
  EXPECT_THAT(P(e, Affordance::kLiquidContainment), Lt(0.01));
  EXPECT_THAT(e.contained_depth_m, Gt(0.05));
  EXPECT_THAT(P(e, Affordance::kContainment), Gt(0.99));
}

TEST(ComputedEvidenceTest, ALyingCylinderRollsAStandingOneDoesNot) {
  const Model can = Prepare(MakeCylinder(0.035, 0.10, 32));
  const PoseEvidence lying = In(can, Eigen::Vector3d::UnitX());
  // A 32-gon's centre moves by 1/cos(180/32 deg) - 1 = 0.5% between facets, a tenth of the
  // 5% allowed.
  EXPECT_THAT(lying.rolling_height_change, Lt(0.006));
  EXPECT_THAT(P(lying, Affordance::kRollable), Gt(0.95));
  EXPECT_THAT(P(lying, Affordance::kStackableOnto), Lt(0.01));
  const PoseEvidence standing = In(can, Eigen::Vector3d::UnitZ());
  EXPECT_THAT(standing.rolling_height_change, Gt(0.15));  // it tips over its rim and falls
  EXPECT_THAT(P(standing, Affordance::kRollable), Lt(0.01));
  EXPECT_THAT(P(standing, Affordance::kStackableOnto), Gt(0.99));
}

TEST(ComputedEvidenceTest, ASphereRollsInEveryStablePoseAndCarriesNoLoad) {
  const TriangleMesh ball_mesh = MakeIcosphere(0.12, 2);
  const Model ball = Prepare(ball_mesh);
  const ConvexHull hull = *ComputeConvexHull(ball_mesh.vertices);
  const StablePoseResult poses = ComputeStablePoses(hull, ball.com);
  ASSERT_FALSE(poses.poses.empty());
  for (const StablePose& pose : poses.poses) {
    const PoseEvidence e =
        ComputePoseEvidence(ball.mesh, ball.hull, ball.com, pose.table_from_model.matrix(), {});
    EXPECT_THAT(P(e, Affordance::kRollable), Gt(0.9)) << "pose up " << pose.up.transpose();
    // Its level top (the facets within 10 degrees of level) is far narrower than a 5 cm load.
    EXPECT_THAT(e.flat_top_diameter_m, Lt(0.04));
    EXPECT_THAT(P(e, Affordance::kStackableOnto), Lt(0.5));
    EXPECT_THAT(P(e, Affordance::kContainment), Lt(0.01));
  }
}

// A table or stool: a top slab on four legs.
TriangleMesh Furniture(double top_w, double top_d, double height) {
  TriangleMesh m = MakeBox({-top_w / 2, -top_d / 2, height - 0.03}, {top_w / 2, top_d / 2, height});
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      const double x = sx * (top_w / 2 - 0.03), y = sy * (top_d / 2 - 0.03);
      AppendMesh(m, MakeBox({x - 0.02, y - 0.02, 0}, {x + 0.02, y + 0.02, height - 0.03}));
    }
  }
  return m;
}

TEST(ComputedEvidenceTest, ATableTopCarriesALoadAndAStoolIsASeat) {
  const Model table = Prepare(Furniture(1.2, 0.8, 0.75));
  const PoseEvidence t = In(table, Eigen::Vector3d::UnitZ());
  EXPECT_THAT(t.flat_top_height_m, DoubleNear(0.75, 1e-9));
  EXPECT_THAT(P(t, Affordance::kStackableOnto), Gt(0.99));
  EXPECT_THAT(P(t, Affordance::kSittable), Lt(0.01));  // above any seat height

  const Model stool = Prepare(Furniture(0.4, 0.4, 0.45));
  const PoseEvidence s = In(stool, Eigen::Vector3d::UnitZ());
  EXPECT_THAT(s.seat_height_m, DoubleNear(0.45, 1e-9));
  EXPECT_THAT(s.seat_diameter_m, DoubleNear(0.40, 2 * s.voxel_m));
  EXPECT_THAT(P(s, Affordance::kSittable), Gt(0.99));
  // Lying on its side, its top is a leg's flank: too narrow to sit on.
  const PoseEvidence side = In(stool, Eigen::Vector3d::UnitX());
  EXPECT_THAT(P(side, Affordance::kSittable), Lt(0.01));
}

TEST(ComputedEvidenceTest, ProceduralFamiliesStandingUprightMeasureAsTheirLabelsSay) {
  for (const std::string& family : ProceduralFamilies()) {
    for (const ProceduralModel& made : MakeProceduralFamily(family, 3, /*seed=*/3)) {
      const Model m = Prepare(made.mesh);
      const PoseEvidence e = In(m, Eigen::Vector3d::UnitZ());
      for (Affordance a : kAllAffordances) {
        if (a == Affordance::kUnstable) continue;
        const auto& rules = made.rules[static_cast<int>(a)];
        const bool upright = std::count(rules.begin(), rules.end(), "upright") +
                                 std::count(rules.begin(), rules.end(), "any") >
                             0;
        EXPECT_EQ(P(e, a) >= 0.5, upright)
            << made.name << " " << AffordanceName(a) << " p=" << P(e, a);
      }
    }
  }
}

TEST(ComputedEvidenceTest, OptionsOutOfRangeAreRefusedByName) {
  EXPECT_TRUE(ValidateEvidenceOptions({}).ok());
  EvidenceOptions o;
  o.voxels_along_longest = 4;
  EXPECT_THAT(ValidateEvidenceOptions(o).message(), HasSubstr("voxels_along_longest is 4"));
  o = {};
  o.small_object_diameter_m = -0.01;
  EXPECT_THAT(ValidateEvidenceOptions(o).message(), HasSubstr("small_object_diameter_m"));
  o = {};
  o.seat_height_min_m = 0.7;
  EXPECT_THAT(ValidateEvidenceOptions(o).message(), HasSubstr("seat_height_max_m"));
  o = {};
  o.level_tolerance_deg = std::nan("");
  EXPECT_EQ(ValidateEvidenceOptions(o).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace afford
