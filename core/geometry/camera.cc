#include "core/geometry/camera.h"

#include <cmath>

namespace afford {

CameraModel KinectCamera(int width_px) {
  const double scale = width_px / 640.0;
  CameraModel camera;
  camera.width_px = width_px;
  camera.height_px = static_cast<int>(std::lround(480 * scale));
  camera.fx_px = camera.fy_px = 525 * scale;
  camera.cx_px = (camera.width_px - 1) / 2.0;
  camera.cy_px = (camera.height_px - 1) / 2.0;
  return camera;
}

CameraModel Supersampled(const CameraModel& c, int s) {
  CameraModel fine;
  fine.width_px = c.width_px * s;
  fine.height_px = c.height_px * s;
  fine.fx_px = c.fx_px * s;
  fine.fy_px = c.fy_px * s;
  fine.cx_px = c.cx_px * s + 0.5 * (s - 1);
  fine.cy_px = c.cy_px * s + 0.5 * (s - 1);
  return fine;
}

Eigen::Isometry3d CameraLookingAlong(const Eigen::Vector3d& eye, const Eigen::Vector3d& forward,
                                     const Eigen::Vector3d& up) {
  Eigen::Vector3d right = forward.cross(up);
  if (right.norm() < 1e-6) {
    const Eigen::Vector3d a = forward.cwiseAbs();
    const Eigen::Vector3d other = a.x() <= a.y() && a.x() <= a.z() ? Eigen::Vector3d::UnitX()
                                  : a.y() <= a.z()                 ? Eigen::Vector3d::UnitY()
                                                                   : Eigen::Vector3d::UnitZ();
    right = forward.cross(other);
  }
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_camera;
  world_from_camera << right, down, forward;
  Eigen::Isometry3d camera_from_world = Eigen::Isometry3d::Identity();
  camera_from_world.linear() = world_from_camera.transpose();
  camera_from_world.translation() = -(world_from_camera.transpose() * eye);
  return camera_from_world;
}

Eigen::Isometry3d CameraLookingAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                                  const Eigen::Vector3d& up) {
  return CameraLookingAlong(eye, (target - eye).normalized(), up);
}

}  // namespace afford
