#pragma once
// Camera motion between frames from ArUco markers on the table (paper 001 §4.3): each marker
// seen in the first frame and in frame i gives T_1j * T_ij^-1 (first camera from camera i);
// these are combined. The paper averages x, y, z, roll, pitch and yaw component by
// component; a proper rotation mean with outlier markers rejected, or one pose fitted to the
// corners of every common marker at once, do better (bench/annotation_bench measures it).

#include <Eigen/Geometry>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/frames/depth_frame.h"

namespace afford {

struct MarkerOptions {
  std::string dictionary = "DICT_4X4_50";  // an OpenCV predefined dictionary name
  double marker_length_m = 0.05;           // printed side of the black square
};

// The OpenCV dictionary names MarkerOptions accepts, for messages.
const std::vector<std::string>& MarkerDictionaryNames();
// OpenCV's predefined-dictionary constant for a name; INVALID_ARGUMENT (listing the names)
// for an unknown one.
absl::StatusOr<int> MarkerDictionaryId(const std::string& name);

struct MarkerPose {
  int id = 0;
  Eigen::Isometry3d camera_from_marker = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector2d> corners_px;  // as detected (sub-pixel), ArUco order
};

// Markers seen in a colour image (PNG/JPEG bytes, or 8-bit BGR rows when `bgr` is given). Each
// marker's pose by IPPE on its four corners (lens distortion of `camera` applied).
// INVALID_ARGUMENT for an unknown dictionary (the message lists the names), a non-positive
// marker length, bytes that are no image, or an image whose size is not the camera's.
absl::StatusOr<std::vector<MarkerPose>> DetectMarkers(std::string_view image_bytes,
                                                      const CameraModel& camera,
                                                      const MarkerOptions& options);

// With an RGB-D camera the depth fixes what a small marker's four corners cannot (its
// distance, to a few per cent from 25 pixels): each marker's plane is fitted to the depth
// inside it, its corners are put where their rays meet that plane, and its pose is fitted to
// those corners. Markers with too little depth (< 30 pixels) keep their image-only pose.
// `depth` must be the colour camera's size (registered depth). Returns how many were refined.
int RefineMarkersWithDepth(const DepthImage& depth, const CameraModel& camera,
                           double marker_length_m, std::vector<MarkerPose>& markers);

enum class MotionAverage {
  kPaperEuler,    // per-component mean of x, y, z, roll, pitch, yaw (the paper)
  kRotationMean,  // chordal L2 rotation mean, markers beyond 3x the median spread rejected
  kJointPnp,      // one pose fitted to all corners of the common markers (RANSAC + refine)
};

struct CameraMotion {
  Eigen::Isometry3d first_from_current = Eigen::Isometry3d::Identity();
  std::vector<int> markers_used;      // ids, ascending
  std::vector<int> markers_rejected;  // as outliers
  double spread_deg = 0;              // median angle of the per-marker estimates to the result
};

// FAILED_PRECONDITION when no marker of `first` is among `current` (the message lists both).
absl::StatusOr<CameraMotion> EstimateCameraMotion(const std::vector<MarkerPose>& first,
                                                  const std::vector<MarkerPose>& current,
                                                  const CameraModel& camera, double marker_length_m,
                                                  MotionAverage average);

// Angle of the relative rotation, degrees.
double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace afford
