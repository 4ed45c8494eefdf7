#pragma once
// Depth frames as robots send them (OpenNI / ROS 16UC1 millimetres, TUM-style 5000 per metre,
// 32-bit float metres, or 16-bit PNG), decoded and checked, and back-projected into an
// organised point cloud in the camera frame (OpenCV convention: x right, y down, z forward).

#include <Eigen/Core>
#include <cstdint>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/camera.h"

namespace afford {

enum class DepthEncoding { k16UC1, k32FC1, kPng16 };

struct EncodedDepthFrame {
  CameraModel camera;
  DepthEncoding encoding = DepthEncoding::k16UC1;
  double depth_units_per_m = 1000;  // 16-bit encodings: metres = value / this
  std::string_view data;
};

// Row-major metres; NaN where the sensor gave no depth (0, NaN, Inf or negative).
struct DepthImage {
  int width_px = 0;
  int height_px = 0;
  std::vector<float> depth_m;
  int valid_pixels = 0;
  float At(int x, int y) const { return depth_m[static_cast<size_t>(y) * width_px + x]; }
};

// Largest accepted frame side, against absurd sizes before any allocation.
inline constexpr int kMaxFrameSidePx = 8192;

// INVALID_ARGUMENT, with a message that says what was expected, for: a size that is not
// positive or too large, a data length that does not match size and encoding, a PNG that is
// not 16-bit single channel or not the announced size, a depth scale that is not positive,
// intrinsics that are zero, negative or not finite, a distortion vector of a length OpenCV does
// not know, and a frame without a single valid depth pixel.
absl::StatusOr<DepthImage> DecodeDepthFrame(const EncodedDepthFrame& frame);

// Points in metres, camera frame, row-major like the image; NaN for pixels without depth.
// With distortion, pixels are undistorted first.
struct OrganizedCloud {
  int width_px = 0;
  int height_px = 0;
  std::vector<Eigen::Vector3f> points;
  // The camera the frame was taken with; fx_px == 0 when unknown (a cloud read from a file).
  CameraModel camera;
  const Eigen::Vector3f& At(int x, int y) const {
    return points[static_cast<size_t>(y) * width_px + x];
  }
};
OrganizedCloud BackProject(const DepthImage& depth, const CameraModel& camera);

}  // namespace afford
