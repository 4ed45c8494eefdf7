#pragma once
// The one camera model of the project, for real sensors and rendered images alike: pinhole
// intrinsics of an image of width x height pixels, OpenCV's convention (x right, y down, z
// forward; pixel centres at integer coordinates), and a real sensor's lens distortion. Also
// the one way to place a camera: looking from an eye along a direction, its image's up towards
// a given up.

#include <Eigen/Geometry>
#include <vector>

namespace afford {

struct CameraModel {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;
  std::vector<double> distortion;  // OpenCV order k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [tx ty]]]]
};

// A Kinect's field of view (f = 525 px at 640 x 480), scaled to `width_px`, centred.
CameraModel KinectCamera(int width_px = 640);

// The same image on an s-times finer grid: pixel x covers fine pixels s*x .. s*x + s - 1. Lens
// distortion is dropped (the rasteriser does not render it).
CameraModel Supersampled(const CameraModel& camera, int s);

// The camera at `eye` looking along `forward` (unit), rolled so that the image's up (-y) lies
// towards `up`; where `forward` is (within 1e-6) along `up`, towards the world axis least
// along `forward`. Returns camera_from_world.
Eigen::Isometry3d CameraLookingAlong(const Eigen::Vector3d& eye, const Eigen::Vector3d& forward,
                                     const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

// The camera at `eye` looking at `target`.
Eigen::Isometry3d CameraLookingAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                                  const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

}  // namespace afford
