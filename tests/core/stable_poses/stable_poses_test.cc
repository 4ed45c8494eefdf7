#include "core/stable_poses/stable_poses.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/geometry/convex_hull.h"
#include "core/geometry/mass_properties.h"
#include "core/geometry/primitives.h"

namespace afford {
namespace {

// The stable poses of a closed mesh; a hull that cannot be made fails the test (returning no
// poses) instead of crashing it.
StablePoseResult PosesOf(const TriangleMesh& mesh) {
  const MassProperties mass = ComputeMassProperties(mesh);
  absl::StatusOr<ConvexHull> hull = ComputeConvexHull(mesh.vertices);
  if (!hull.ok()) {
    ADD_FAILURE() << hull.status();
    return {};
  }
  return ComputeStablePoses(*hull, mass.center_of_mass);
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

TEST(SolidAngleTest, OctantTriangleIsAnEighthOfTheSphere) {
  const double omega = TriangleSolidAngle({1, 0, 0}, {0, 1, 0}, {0, 0, 1});
  EXPECT_NEAR(omega, 4 * M_PI / 8, 1e-12);
  EXPECT_NEAR(TriangleSolidAngle({1, 0, 0}, {0, 0, 1}, {0, 1, 0}), -4 * M_PI / 8, 1e-12);
}

TEST(StablePosesTest, CubeHasSixEquallyLikelyPoses) {
  const StablePoseResult result = PosesOf(MakeBox({-0.05, -0.05, -0.05}, {0.05, 0.05, 0.05}));
  EXPECT_EQ(result.planar_faces, 6);
  ASSERT_EQ(result.poses.size(), 6u);
  for (const StablePose& pose : result.poses) {
    EXPECT_NEAR(pose.probability, 1.0 / 6.0, 1e-9);
    EXPECT_NEAR(pose.stability_margin_m, 0.05, 1e-9);
    EXPECT_NEAR(pose.com_height_m, 0.05, 1e-9);
    EXPECT_NEAR(pose.tipping_angle_rad, M_PI / 4, 1e-9);
    EXPECT_NEAR(pose.support_area_m2, 0.01, 1e-9);
    EXPECT_EQ(pose.support_polygon.size(), 4u);
    // Exactly one axis direction.
    EXPECT_NEAR(pose.up.cwiseAbs().maxCoeff(), 1.0, 1e-12);
  }
  EXPECT_NEAR(result.unresolved_probability, 0.0, 1e-12);
}

TEST(StablePosesTest, BoxProbabilitiesOrderByFaceSize) {
  // 0.3 x 0.2 x 0.1: the largest faces (normal +-Z) come first, then +-Y, then +-X.
  const StablePoseResult result = PosesOf(MakeBox({0, 0, 0}, {0.3, 0.2, 0.1}));
  ASSERT_EQ(result.poses.size(), 6u);
  const int expected_axis[6] = {2, 2, 1, 1, 0, 0};
  double total = 0;
  for (int i = 0; i < 6; ++i) {
    int axis;
    result.poses[i].up.cwiseAbs().maxCoeff(&axis);
    EXPECT_EQ(axis, expected_axis[i]) << "pose " << i;
    total += result.poses[i].probability;
  }
  EXPECT_NEAR(total, 1.0, 1e-9);
  EXPECT_NEAR(result.poses[0].probability, result.poses[1].probability, 1e-9);
  EXPECT_GT(result.poses[1].probability, result.poses[2].probability + 0.01);
  EXPECT_GT(result.poses[3].probability, result.poses[4].probability + 0.01);
  // Resting on the 0.3 x 0.2 face: centre of mass 0.05 high, 0.1 from the nearest edge.
  EXPECT_NEAR(result.poses[0].com_height_m, 0.05, 1e-9);
  EXPECT_NEAR(result.poses[0].stability_margin_m, 0.1, 1e-9);
}

TEST(StablePosesTest, RegularTetrahedronHasFourPoses) {
  const StablePoseResult result = PosesOf(MakeRegularTetrahedron(0.1));
  ASSERT_EQ(result.poses.size(), 4u);
  for (const StablePose& pose : result.poses) {
    EXPECT_NEAR(pose.probability, 0.25, 1e-9);
    // The inradius is edge / sqrt(24); the centroid of a face is edge / (2 sqrt 3) from its sides.
    EXPECT_NEAR(pose.com_height_m, 0.1 / std::sqrt(24.0), 1e-9);
    EXPECT_NEAR(pose.stability_margin_m, 0.1 / (2 * std::sqrt(3.0)), 1e-9);
    EXPECT_EQ(pose.support_polygon.size(), 3u);
  }
}

TEST(StablePosesTest, CylinderRestsOnItsCapsAndItsSides) {
  const int segments = 24;
  const StablePoseResult result = PosesOf(MakeCylinder(0.03, 0.12, segments));
  // Two caps plus one pose per side facet (15 degrees apart: never merged).
  ASSERT_EQ(result.poses.size(), 2u + segments);
  int caps = 0;
  double side_probability = 0;
  for (const StablePose& pose : result.poses) {
    if (std::abs(pose.up.z()) > 0.999) {
      ++caps;
      EXPECT_NEAR(pose.com_height_m, 0.06, 1e-9);
    } else {
      EXPECT_NEAR(pose.up.z(), 0.0, 1e-9);
      side_probability += pose.probability;
    }
  }
  EXPECT_EQ(caps, 2);
  // A long cylinder lies on its side far more often than it stands.
  EXPECT_GT(side_probability, 0.8);
}

TEST(StablePosesTest, SphereLikeMeshHasManyTinyMarginPoses) {
  const StablePoseResult result = PosesOf(MakeIcosphere(0.1, 3));  // 1280 faces
  EXPECT_GT(result.poses.size(), 1000u);
  for (const StablePose& pose : result.poses) {
    EXPECT_LT(pose.tipping_angle_rad, 5.0 * M_PI / 180.0);
    EXPECT_GT(pose.stability_margin_m, 0.0);
  }
}

TEST(StablePosesTest, TableFromModelPutsTheSupportOnTheTable) {
  const StablePoseResult result = PosesOf(MakeBox({0, 0, 0}, {0.3, 0.2, 0.1}));
  const TriangleMesh box = MakeBox({0, 0, 0}, {0.3, 0.2, 0.1});
  for (const StablePose& pose : result.poses) {
    double lowest = 1e9;
    for (const auto& v : box.vertices) lowest = std::min(lowest, (pose.table_from_model * v).z());
    EXPECT_NEAR(lowest, 0.0, 1e-9);
    const Eigen::Vector3d up_in_table = pose.table_from_model.linear() * pose.up;
    EXPECT_NEAR(AngleDeg(up_in_table, Eigen::Vector3d::UnitZ()), 0.0, 1e-6);
    const Eigen::Vector3d com = pose.table_from_model * Eigen::Vector3d(0.15, 0.1, 0.05);
    EXPECT_NEAR(com.x(), 0.0, 1e-9);
    EXPECT_NEAR(com.y(), 0.0, 1e-9);
    EXPECT_NEAR(com.z(), pose.com_height_m, 1e-9);
  }
}

TEST(StablePosesTest, UnstableFaceTopplesOntoItsNeighbour) {
  // A prism over the obtuse triangle A(0,0) B(0.2,0) C(0.3,0.05): the centre of mass projects
  // beyond face BC, so resting on BC topples it; AB, AC and the two end caps are stable.
  std::vector<Eigen::Vector3d> points;
  for (double z : {0.0, 0.2}) {
    points.emplace_back(0, 0, z);
    points.emplace_back(0.2, 0, z);
    points.emplace_back(0.3, 0.05, z);
  }
  auto hull = ComputeConvexHull(points);
  ASSERT_TRUE(hull.ok()) << hull.status();
  const Eigen::Vector3d com(0.5 / 3, 0.05 / 3, 0.1);
  const StablePoseResult result = ComputeStablePoses(*hull, com);
  EXPECT_EQ(result.planar_faces, 5);
  ASSERT_EQ(result.poses.size(), 4u);
  double total = 0;
  for (const StablePose& pose : result.poses) {
    total += pose.probability;
    const Eigen::Vector3d bc_outward = Eigen::Vector3d(0.05, -0.1, 0).normalized();
    EXPECT_LT(AngleDeg(pose.up, bc_outward), 179.0) << "BC is no stable pose";
  }
  EXPECT_NEAR(total, 1.0, 1e-9);
  EXPECT_NEAR(result.unresolved_probability, 0.0, 1e-12);
}

// An independent check of the probabilities: drop directions sampled uniformly; the face hit by
// the ray from the centre of mass, found directly on the prism's five planes; then toppled by
// quasi-static rolling in the prism's cross-section (a side whose foot of the centre of mass
// lies beyond an end of the side rolls about that corner onto the next side) until a side
// holds. The obtuse prism's side BC topples onto AB, so the rolling is exercised.
TEST(StablePosesTest, SampledDropsWithTopplingMatchTheProbabilities) {
  const std::vector<Eigen::Vector2d> corners = {{0, 0}, {0.2, 0}, {0.3, 0.05}};  // A, B, C
  const double length = 0.2;
  std::vector<Eigen::Vector3d> points;
  for (double z : {0.0, length}) {
    for (const Eigen::Vector2d& c : corners) points.emplace_back(c.x(), c.y(), z);
  }
  absl::StatusOr<ConvexHull> hull = ComputeConvexHull(points);
  ASSERT_TRUE(hull.ok()) << hull.status();
  const Eigen::Vector2d centroid = (corners[0] + corners[1] + corners[2]) / 3;
  const Eigen::Vector3d com(centroid.x(), centroid.y(), length / 2);
  const StablePoseResult result = ComputeStablePoses(*hull, com);

  // Side k runs from corner k to corner k + 1 (counter-clockwise: its outward normal is the
  // edge turned clockwise).
  auto side_normal = [&](int k) {
    const Eigen::Vector2d e = corners[(k + 1) % 3] - corners[k];
    return Eigen::Vector2d(e.y(), -e.x()).normalized();
  };
  // Where a side resting on the table rolls to: itself when the centre's foot is on it.
  auto settle = [&](int k) {
    for (int step = 0; step < 3; ++step) {
      const Eigen::Vector2d a = corners[k], e = corners[(k + 1) % 3] - a;
      const double t = (centroid - a).dot(e) / e.squaredNorm();
      if (t < 0) {
        k = (k + 2) % 3;  // about corner k onto the side ending there
      } else if (t > 1) {
        k = (k + 1) % 3;  // about corner k + 1 onto the side starting there
      } else {
        return k;
      }
    }
    return -1;  // a triangle always holds on some side
  };
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  const int samples = 200000;
  std::vector<int> rest(4, 0);  // sides 0..2, then the end caps together
  int toppled = 0;
  for (int i = 0; i < samples; ++i) {
    Eigen::Vector3d d(normal(rng), normal(rng), normal(rng));
    d.normalize();
    // The nearest plane the ray from the centre leaves through.
    double nearest = std::abs(d.z()) > 0 ? (length / 2) / std::abs(d.z()) : 1e9;
    int hit = 3;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d n = side_normal(k);
      const double along = n.dot(Eigen::Vector2d(d.x(), d.y()));
      if (along <= 0) continue;
      const double t = n.dot(corners[k] - centroid) / along;
      if (t < nearest) {
        nearest = t;
        hit = k;
      }
    }
    const int settled = hit == 3 ? 3 : settle(hit);
    ASSERT_GE(settled, 0);
    toppled += settled != hit;
    ++rest[settled];
  }
  EXPECT_GT(toppled, samples / 20) << "side BC must be hit and topple";
  EXPECT_EQ(rest[1], 0) << "nothing rests on BC";
  std::vector<double> predicted(4, 0.0);
  for (const StablePose& pose : result.poses) {
    int side = 3;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d n = side_normal(k);
      if (AngleDeg(-pose.up, Eigen::Vector3d(n.x(), n.y(), 0)) < 1) side = k;
    }
    predicted[side] += pose.probability;
  }
  for (int k = 0; k < 4; ++k) {
    // Binomial standard error at 200k samples is at most 0.0011.
    EXPECT_NEAR(static_cast<double>(rest[k]) / samples, predicted[k], 0.005) << "rest " << k;
  }
}

}  // namespace
}  // namespace afford
