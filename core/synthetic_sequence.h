#pragma once
// Recorded-sequence stand-ins with exact ground truth (paper 001's capture set-up): labelled
// models on a textured table with printed ArUco markers, seen by a moving RGB-D camera. Each
// frame has its colour image (markers, table texture, shaded objects), its depth (with the
// Kinect noise model) and the true camera pose. For tests and the annotation benchmark.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "absl/status/statusor.h"
#include "core/aruco_motion.h"
#include "core/depth_frame.h"
#include "core/mesh.h"
#include "core/part_labels.h"
#include "core/synthetic_scene.h"

namespace afford {

struct SequenceObject {
  const TriangleMesh* mesh = nullptr;
  const std::vector<PartLabel>* labels = nullptr;
  Eigen::Isometry3d world_from_object = Eigen::Isometry3d::Identity();  // table z = 0, +Z up
};

struct SequenceSetup {
  std::vector<SequenceObject> objects;
  MarkerOptions markers;
  // Marker centres on the table (world x, y), by id; markers lie flat, axes along the world's.
  std::vector<std::pair<int, Eigen::Vector2d>> marker_centres;
  CameraModel camera{640, 480, 525, 525, 319.5, 239.5, {}};
  double table_half_size_m = 0.45;
  DepthNoiseModel noise;
};

// `count` markers, ids 0.., evenly on a circle of `radius_m` around the table centre.
std::vector<std::pair<int, Eigen::Vector2d>> MarkerRing(int count, double radius_m);

// Cameras on a circular arc around `target`: `frames` poses, `distance_m` away, elevation
// swinging between the two values, azimuth from `azimuth_start_rad` over `azimuth_span_rad`.
std::vector<Eigen::Isometry3d> OrbitCameras(int frames, double distance_m, double elevation_low_rad,
                                            double elevation_high_rad, double azimuth_start_rad,
                                            double azimuth_span_rad,
                                            const Eigen::Vector3d& target = Eigen::Vector3d::Zero());

struct SequenceFrame {
  Eigen::Isometry3d camera_from_world = Eigen::Isometry3d::Identity();
  std::string rgb_png;
  std::vector<uint16_t> depth_mm;  // 16UC1, millimetres, 0: missing
};

class SyntheticSequence {
 public:
  // INVALID_ARGUMENT for an unknown dictionary, a marker id outside it, or a marker off the
  // table.
  static absl::StatusOr<SyntheticSequence> Make(SequenceSetup setup);

  // Colour at 2x2 supersampling (markers stay crisp), depth with the noise of `seed`.
  absl::StatusOr<SequenceFrame> Render(const Eigen::Isometry3d& camera_from_world,
                                       uint64_t seed) const;

  const SequenceSetup& setup() const { return setup_; }

 private:
  struct Texture;
  SequenceSetup setup_;
  std::shared_ptr<const Texture> texture_;
};

}  // namespace afford
