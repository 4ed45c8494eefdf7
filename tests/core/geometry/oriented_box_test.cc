#include "core/geometry/oriented_box.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace afford {
namespace {

TEST(BoxOnSupportTest, RecoversATurnedBoxStandingOnATiltedSupport) {
  // Points filling a 0.3 x 0.1 x 0.2 m box, turned by 40 degrees about the support's up, on a
  // support tilted by 25 degrees, 1 m in front of the camera.
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(25 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d up = tilt * Eigen::Vector3d::UnitZ();
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(40 * M_PI / 180, up).toRotationMatrix() * tilt;
  const Eigen::Vector3d origin(0.1, -0.05, 1.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d local(0.3 * unit(rng) - 0.15, 0.1 * unit(rng) - 0.05, 0.2 * unit(rng));
    points.push_back((origin + turn * local).cast<float>());
  }
  const OrientedBox box = BoxOnSupport(points, up);
  EXPECT_NEAR(box.extents_m.x(), 0.3, 0.005);
  EXPECT_NEAR(box.extents_m.y(), 0.1, 0.005);
  EXPECT_NEAR(box.extents_m.z(), 0.2, 0.005);
  EXPECT_NEAR(std::abs(box.axes[0].dot(turn * Eigen::Vector3d::UnitX())), 1.0, 1e-3);
  EXPECT_NEAR(box.axes[2].dot(up), 1.0, 1e-12);
  EXPECT_NEAR(box.axes[0].cross(box.axes[1]).dot(box.axes[2]), 1.0, 1e-12);  // right-handed
  EXPECT_LT((box.centre - (origin + turn * Eigen::Vector3d(0, 0, 0.1))).norm(), 0.005);
}

TEST(BoxOnSupportTest, NoPointsGiveAZeroBox) {
  const OrientedBox box = BoxOnSupport({}, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(box.extents_m, Eigen::Vector3d::Zero());
  EXPECT_EQ(box.centre, Eigen::Vector3d::Zero());
}

}  // namespace
}  // namespace afford
