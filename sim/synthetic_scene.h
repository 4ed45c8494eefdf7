#pragma once
// Table-top scenes with exact ground truth, rendered by the project's rasteriser: models set
// down on a table in chosen or random stable poses (or tilted out of them), seen by a camera
// on a viewing sphere, with the depth noise of a Kinect-class sensor. For tests, the
// recognition evaluation and the benchmarks.

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/frames/colour_image.h"
#include "core/frames/depth_frame.h"
#include "core/geometry/camera.h"
#include "core/geometry/mesh.h"
#include "core/stable_poses/stable_poses.h"

namespace afford {

struct SceneModel {
  const TriangleMesh* mesh = nullptr;
  const StablePoseResult* poses = nullptr;
  const std::vector<Rgb>* face_colours = nullptr;  // per face; none: grey
};

struct PlacedObject {
  int model = 0;                         // index into the scene's models
  std::optional<int> stable_pose;        // none: tilted out of its most probable pose
  double x_m = 0, y_m = 0, yaw_rad = 0;  // on the table (world frame, z up)
  double tilt_rad = 0;                   // for a non-stable placement
  double z_m = 0;  // the height of what it rests on: 0 the table, else another object's top
};

// Kinect v1 (structured light), after Khoshelham & Elberink 2012 and Nguyen et al. 2012.
struct DepthNoiseModel {
  bool enabled = true;
  double axial_sigma_at_1m = 0.0028;   // grows with z^2
  double quantisation_at_1m = 0.0029;  // disparity steps: depth steps grow with z^2
  double edge_jump_m = 0.02;           // pixels beside a depth jump this large ...
  double edge_dropout = 0.6;           // ... are missing with this probability
  double random_dropout = 0.01;
};

// A RealSense D400-class active stereo camera at 640 x 480: depth from subpixel disparity,
// sigma_z = z^2 sigma_d / (f b) with f = 385 px, b = 50 mm, sigma_d = 0.08 px (Intel's depth
// RMS figure), finely quantised, with more holes at edges and on dark or shiny surfaces.
DepthNoiseModel RealSenseNoise();

struct SceneOptions {
  CameraModel camera{640, 480, 525, 525, 319.5, 239.5, {}};
  double camera_distance_m = 0.9;
  double camera_elevation_rad = 0.9;  // above the table plane
  double camera_azimuth_rad = -1.5708;
  Eigen::Vector3d look_at = Eigen::Vector3d::Zero();
  double table_half_size_m = 0.6;
  DepthNoiseModel noise;
  uint64_t seed = 1;
};

struct SyntheticScene {
  DepthImage depth;                // metres, NaN where missing
  std::vector<uint16_t> depth_mm;  // the same as a 16UC1 frame (0: missing)
  Eigen::Isometry3d camera_from_world = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Isometry3d> camera_from_object;  // per placed object
  std::vector<int> visible_pixels;                    // per placed object, after occlusion
  std::vector<int32_t> object_index;  // per pixel: placed object, -1 table or nothing
  // The colour image registered to the depth: each surface's colour (objects without face
  // colours grey, the table beige) shaded by its slant to the camera, which lights the scene;
  // black where nothing was drawn. Free of noise.
  ColourImage colour;
};

// The objects must not intersect (the caller spaces them); a placed object's bottom rests on
// the table (z = 0). INVALID_ARGUMENT for a model index or stable pose out of range.
absl::StatusOr<SyntheticScene> RenderScene(const std::vector<SceneModel>& models,
                                           const std::vector<PlacedObject>& objects,
                                           const SceneOptions& options);

// A random layout of `count` objects on a grid of spots (no two share one), each in a stable
// pose drawn by its probability, or with `unstable_share` tilted out of it by 20-40 degrees.
std::vector<PlacedObject> RandomLayout(const std::vector<SceneModel>& models, int count,
                                       double unstable_share, uint64_t seed);

// The sensor noise of `noise` applied to a clean depth image, reproducibly for `seed`.
void AddDepthNoise(const DepthNoiseModel& noise, uint64_t seed, DepthImage& depth);

// PNG bytes of a 16-bit depth image (the frame as a sensor driver writes it).
absl::StatusOr<std::string> EncodeDepthPng(const std::vector<uint16_t>& depth, int width,
                                           int height);

}  // namespace afford
