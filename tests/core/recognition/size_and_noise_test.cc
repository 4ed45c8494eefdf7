// The physical measures recognition leans on at a distance: a view's points thinned evenly, a
// model's and a cluster's size standing on a support, and the depth noise along the rays.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/geometry/nearest_points.h"
#include "core/recognition/model_measures.h"
#include "core/recognition/model_views.h"
#include "core/recognition/segmentation.h"
#include "core/recognition/size_prior.h"

namespace afford {
namespace {

// A 1 m square on a 6 mm grid (27889 points) kept to 1000: at most 1000, all of them points of
// the square, and every point of the square within 1.5 spacings (the median distance between
// kept neighbours) of a kept one.
TEST(ThinEvenlyTest, KeepsFewEnoughPointsSpreadOverTheSurface) {
  std::vector<Eigen::Vector3f> square;
  for (int i = 0; i <= 166; ++i)
    for (int j = 0; j <= 166; ++j) square.emplace_back(0.006f * i, 0.006f * j, 1.0f);
  const std::vector<Eigen::Vector3f> kept = ThinEvenly(square, 0.006, 1000);
  ASSERT_LE(kept.size(), 1000u);
  ASSERT_GE(kept.size(), 500u);
  const NearestPoints all(square);
  for (const Eigen::Vector3f& p : kept) EXPECT_TRUE(all.AnyWithin(p, 1e-12f));
  const float spacing = PointSpacing({ModelView{Eigen::Isometry3d::Identity(), kept, {}}});
  ASSERT_GT(spacing, 0.02f);
  const NearestPoints index(kept);
  const float reach = 1.5f * spacing;
  for (const Eigen::Vector3f& p : square)
    ASSERT_TRUE(index.AnyWithin(p, reach * reach)) << p.transpose();
  // Fewer points than asked are kept as they are.
  EXPECT_EQ(ThinEvenly(kept, 0.006, 1000).size(), kept.size());
}

// A 0.4 x 0.2 x 0.1 m box's corners: standing on its large face 0.1 m high with a 0.4 x 0.2
// footprint, on its end 0.4 m high.
TEST(SizeInPoseTest, HeightAndFootprintOfABoxInTwoPoses) {
  std::vector<Eigen::Vector3f> corners;
  for (const float x : {0.f, 0.4f})
    for (const float y : {0.f, 0.2f})
      for (const float z : {0.f, 0.1f}) corners.emplace_back(x, y, z);
  const StandingSize flat = SizeInPose(corners, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(flat.height_m, 0.1, 1e-6);
  EXPECT_NEAR(flat.long_m, 0.4, 1e-6);
  EXPECT_NEAR(flat.short_m, 0.2, 1e-6);
  const StandingSize end = SizeInPose(corners, -Eigen::Vector3d::UnitX());
  EXPECT_NEAR(end.height_m, 0.4, 1e-6);
  EXPECT_NEAR(end.long_m, 0.2, 1e-6);
  EXPECT_NEAR(end.short_m, 0.1, 1e-6);
}

// Points of a 0.5 m high post standing on a plane: its height is the 98th percentile of theirs.
TEST(SizeOnSupportTest, AClusterStandsAsHighAsItsTop) {
  TablePlane floor;
  floor.normal = Eigen::Vector3f::UnitZ();
  floor.offset_m = 0;
  std::vector<Eigen::Vector3f> post;
  for (int k = 0; k <= 100; ++k)
    for (const float x : {0.f, 0.05f}) post.emplace_back(x, 0.f, 0.005f * k);
  const StandingSize size = SizeOnSupport(post, floor);
  EXPECT_NEAR(size.height_m, 0.49, 0.006);
  EXPECT_NEAR(size.long_m, 0.04, 0.011);  // the 10th to the 90th percentile of 0 and 0.05
}

// A floor 1.2 m below a camera pitched down 20 degrees, its depth noisy by 3 mm at 1 m growing
// with z^2: the noise along the rays is the sensor's, the spread across the floor less than
// half of it (the floor is seen at a low angle).
TEST(AxialNoiseTest, AFloorSeenAtALowAngleGivesTheSensorsDepthNoise) {
  constexpr double kSigmaAt1m = 0.003, kHeight = 1.2, kPitch = 20 * M_PI / 180;
  const CameraModel camera{640, 480, 525, 525, 319.5, 239.5, {}};
  const Eigen::Vector3d normal(0, -std::cos(kPitch), -std::sin(kPitch));
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0, 1);
  OrganizedCloud cloud;
  cloud.width_px = camera.width_px;
  cloud.height_px = camera.height_px;
  cloud.camera = camera;
  for (int y = 0; y < camera.height_px; ++y) {
    for (int x = 0; x < camera.width_px; ++x) {
      const Eigen::Vector3d ray((x - camera.cx_px) / camera.fx_px,
                                (y - camera.cy_px) / camera.fy_px, 1);
      const double along = normal.dot(ray);
      const double z = along < 0 ? -kHeight / along : 0;
      if (z <= 0 || z > 8) {
        cloud.points.emplace_back(NAN, NAN, NAN);
        continue;
      }
      const double noisy = z + kSigmaAt1m * z * z * gauss(rng);
      cloud.points.push_back((noisy * ray).cast<float>());
    }
  }
  auto segmentation = SegmentScene(cloud);
  ASSERT_TRUE(segmentation.ok()) << segmentation.status();
  EXPECT_NEAR(segmentation->plane.offset_m, kHeight, 0.02);
  EXPECT_NEAR(segmentation->axial_noise_at_1m, kSigmaAt1m, 0.15 * kSigmaAt1m);
  EXPECT_LT(segmentation->depth_noise_at_1m, 0.5 * kSigmaAt1m);
}

}  // namespace
}  // namespace afford
