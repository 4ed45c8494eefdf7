#include "core/stable_poses/pose_groups.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace afford {
namespace {

TEST(MatchStablePoseTest, NearestUpWithinTolerance) {
  const std::vector<Eigen::Vector3d> ups = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}};
  // Object frame = camera frame rotated; the table normal seen in the camera.
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
  EXPECT_EQ(MatchStablePose(camera_from_object, Eigen::Vector3f(0, 0, 1), ups), 0);
  EXPECT_EQ(MatchStablePose(camera_from_object, Eigen::Vector3f(0.999f, 0, 0.04f), ups), 2);
  EXPECT_FALSE(
      MatchStablePose(camera_from_object, Eigen::Vector3f(0.7f, 0.7f, 0), ups).has_value());
}

TEST(GroupStablePosesTest, UpsWithin20DegreesThroughOthersAreOneGroupLargestShareFirst) {
  auto tilted = [](double deg) {  // from +z towards +y
    return Eigen::Vector3d(0, std::sin(deg * M_PI / 180), std::cos(deg * M_PI / 180));
  };
  // 0, 15 and 30 degrees are linked through 15 (0 and 30 are 30 apart); 60 is alone; so are
  // -z and +x. Unnormalised ups count by direction.
  const std::vector<Eigen::Vector3d> ups = {tilted(0),  {2, 0, 0},  tilted(15),
                                            tilted(30), {0, 0, -1}, tilted(60)};
  const std::vector<double> probabilities = {0.1, 0.3, 0.25, 0.05, 0.2, 0.1};
  const std::vector<StablePoseGroup> groups = GroupStablePoses(ups, probabilities);
  ASSERT_EQ(groups.size(), 4u);
  EXPECT_EQ(groups[0].likeliest, 2u);
  EXPECT_NEAR(groups[0].share, 0.4, 1e-12);
  EXPECT_EQ(groups[1].likeliest, 1u);
  EXPECT_NEAR(groups[1].share, 0.3, 1e-12);
  EXPECT_EQ(groups[2].likeliest, 4u);
  EXPECT_NEAR(groups[2].share, 0.2, 1e-12);
  EXPECT_EQ(groups[3].likeliest, 5u);
  EXPECT_NEAR(groups[3].share, 0.1, 1e-12);
  EXPECT_TRUE(GroupStablePoses({}, {}).empty());
}

}  // namespace
}  // namespace afford
