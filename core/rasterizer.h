#pragma once
// A software triangle rasteriser with a z-buffer: depth, face and object index per pixel.
// No display or GPU needed. Camera convention is OpenCV's: x right, y down, z forward.

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "core/depth_frame.h"
#include "core/mesh.h"

namespace afford {

struct PinholeCamera {
  double fx_px = 525, fy_px = 525, cx_px = 319.5, cy_px = 239.5;
  int width_px = 640, height_px = 480;
  double near_m = 0.01;  // triangles with a corner nearer than this are skipped
};

// The pinhole part of a sensor's camera model (lens distortion is not rendered). With
// `supersample` s, an s-times finer grid over the same image: pixel x covers fine pixels
// s*x .. s*x + s - 1 (pixel centres are integers).
PinholeCamera PinholeFromCamera(const CameraModel& camera, int supersample = 1);

struct RenderBuffers {
  int width_px = 0, height_px = 0;
  std::vector<float> depth_m;     // 0 where nothing was drawn
  std::vector<int32_t> face;      // -1 where nothing was drawn
  std::vector<int32_t> object;    // -1 where nothing was drawn

  void Reset(int width, int height);
  size_t Index(int x, int y) const { return static_cast<size_t>(y) * width_px + x; }
};

// Draws `mesh` into `buffers` (which must match the camera size), keeping the nearest surface.
void RasterizeMesh(const TriangleMesh& mesh, const Eigen::Isometry3d& camera_from_object,
                   const PinholeCamera& camera, int32_t object_id, RenderBuffers& buffers);

}  // namespace afford
