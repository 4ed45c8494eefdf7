#pragma once
// Recorded-sequence stand-ins with exact ground truth (paper 001's capture set-up): labelled
// models on a textured table with printed ArUco markers, seen by a moving RGB-D camera. Each
// frame has its colour image (markers, table texture, shaded objects), its depth (with the
// Kinect noise model) and the true camera pose. For tests and the annotation benchmark.

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/frames/depth_frame.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"
#include "core/parts/aruco_motion.h"
#include "sim/demo_models.h"
#include "sim/synthetic_scene.h"

namespace afford {

struct SequenceObject {
  std::string model;  // the registered model's name, for pose files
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

// The demo tools and dishes (mug, hammer, knife, spoon, spatula, bowl, from MakeDemoModels(),
// which must outlive the setup) on a table ringed by 12 markers of 5 cm: the scene of the
// annotation tests, benchmark and docs.
SequenceSetup DemoToolTable(const std::vector<struct DemoModel>& demos);

// `count` markers, ids 0.., evenly on a circle of `radius_m` around the table centre.
std::vector<std::pair<int, Eigen::Vector2d>> MarkerRing(int count, double radius_m);

// Cameras on a circular arc around `target`: `frames` poses, `distance_m` away, elevation
// swinging between the two values, azimuth from `azimuth_start_rad` over `azimuth_span_rad`.
std::vector<Eigen::Isometry3d> OrbitCameras(
    int frames, double distance_m, double elevation_low_rad, double elevation_high_rad,
    double azimuth_start_rad, double azimuth_span_rad,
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

// Writes frames as a recorded sequence in `affordctl annotate sequence`'s input layout, with
// the ground truth beside it: DIR/rgb/NNNNNN.png, DIR/depth/NNNNNN.png (16-bit, mm),
// DIR/truth/labels/NNNNNN.png (palette, rasterised), DIR/truth/first_poses.json (every
// object's camera_from_object in frame 0, the poses-file shape) and DIR/truth/cameras.json
// (camera_from_world per frame). `progress` is called after each frame.
absl::Status WriteSequenceFiles(const SyntheticSequence& sequence,
                                const std::vector<Eigen::Isometry3d>& cameras,
                                const std::string& dir, uint64_t seed,
                                const std::function<void(int done)>& progress = nullptr);

}  // namespace afford
