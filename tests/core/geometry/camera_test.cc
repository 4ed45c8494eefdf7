#include "core/geometry/camera.h"

#include <gtest/gtest.h>

namespace afford {
namespace {

// Where a world point lands in the image of `camera` placed at `camera_from_world`.
Eigen::Vector2d Project(const CameraModel& camera, const Eigen::Isometry3d& camera_from_world,
                        const Eigen::Vector3d& point) {
  const Eigen::Vector3d p = camera_from_world * point;
  return {camera.fx_px * p.x() / p.z() + camera.cx_px, camera.fy_px * p.y() / p.z() + camera.cy_px};
}

TEST(CameraLookingAtTest, TheTargetIsInTheImageCentreAndUpIsUp) {
  const CameraModel camera = KinectCamera();
  const Eigen::Isometry3d camera_from_world =
      CameraLookingAt(Eigen::Vector3d(0.3, -0.6, 0.7), Eigen::Vector3d(0.1, 0.05, 0.02));
  const Eigen::Vector2d centre = Project(camera, camera_from_world, {0.1, 0.05, 0.02});
  EXPECT_NEAR(centre.x(), camera.cx_px, 1e-9);
  EXPECT_NEAR(centre.y(), camera.cy_px, 1e-9);
  // A point above the target is higher in the image (smaller y), not to either side.
  const Eigen::Vector2d above = Project(camera, camera_from_world, {0.1, 0.05, 0.12});
  EXPECT_LT(above.y(), centre.y() - 10);
  EXPECT_NEAR(above.x(), centre.x(), 1e-6);
  EXPECT_TRUE(camera_from_world.linear().isUnitary(1e-12));
  EXPECT_NEAR(camera_from_world.linear().determinant(), 1.0, 1e-12);
  // The eye is the camera's origin.
  EXPECT_LT((camera_from_world * Eigen::Vector3d(0.3, -0.6, 0.7)).norm(), 1e-12);
}

TEST(CameraLookingAtTest, LookingAlongUpTakesTheAxisLeastAlongTheView) {
  // Straight down onto the table: +Z cannot be the image's up; the x axis is taken instead.
  const Eigen::Isometry3d down = CameraLookingAlong(
      Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, -1), Eigen::Vector3d::UnitZ());
  EXPECT_TRUE(down.linear().isUnitary(1e-12));
  EXPECT_NEAR(down.linear().determinant(), 1.0, 1e-12);
  EXPECT_NEAR((down.linear() * Eigen::Vector3d(0, 0, -1) - Eigen::Vector3d::UnitZ()).norm(), 0,
              1e-12);
  // The camera's y (image down) lies along the world's x axis.
  EXPECT_NEAR(std::abs(down.linear().row(1).dot(Eigen::Vector3d::UnitX())), 1.0, 1e-12);
}

TEST(KinectCameraTest, ScalesTheFieldOfView) {
  const CameraModel full = KinectCamera();
  EXPECT_EQ(full.width_px, 640);
  EXPECT_EQ(full.height_px, 480);
  EXPECT_EQ(full.fx_px, 525);
  EXPECT_EQ(full.cx_px, 319.5);
  EXPECT_EQ(full.cy_px, 239.5);
  const CameraModel half = KinectCamera(320);
  EXPECT_EQ(half.height_px, 240);
  EXPECT_EQ(half.fx_px, 262.5);
  EXPECT_EQ(half.cx_px, 159.5);
}

TEST(SupersampledTest, FinePixelsCoverTheCoarseOnes) {
  CameraModel camera = KinectCamera();
  camera.distortion = {0.1, -0.2, 0, 0};
  const CameraModel fine = Supersampled(camera, 3);
  EXPECT_EQ(fine.width_px, 1920);
  EXPECT_TRUE(fine.distortion.empty());
  // The centre of coarse pixel x is the centre of fine pixels 3x .. 3x + 2, i.e. fine 3x + 1.
  const Eigen::Vector3d ray(0.1, -0.05, 1.0);
  const double coarse_x = camera.fx_px * ray.x() + camera.cx_px;
  const double fine_x = fine.fx_px * ray.x() + fine.cx_px;
  EXPECT_NEAR(fine_x, 3 * coarse_x + 1, 1e-9);
}

}  // namespace
}  // namespace afford
