#pragma once
// A software triangle rasteriser with a z-buffer: depth, face and object index per pixel.
// No display or GPU needed. Camera convention is OpenCV's: x right, y down, z forward.

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/geometry/camera.h"
#include "core/geometry/mesh.h"

namespace afford {

// Surfaces nearer to the camera than this are not drawn (a triangle with a corner nearer is
// skipped).
inline constexpr double kNearPlaneM = 0.01;

struct RenderBuffers {
  int width_px = 0, height_px = 0;
  std::vector<float> depth_m;   // 0 where nothing was drawn
  std::vector<int32_t> face;    // -1 where nothing was drawn
  std::vector<int32_t> object;  // -1 where nothing was drawn

  void Reset(int width, int height);
  size_t Index(int x, int y) const { return static_cast<size_t>(y) * width_px + x; }
};

// Draws `mesh` into `buffers` (which must match the camera size), keeping the nearest surface.
// The camera's pinhole part only: lens distortion is not rendered.
void RasterizeMesh(const TriangleMesh& mesh, const Eigen::Isometry3d& camera_from_object,
                   const CameraModel& camera, int32_t object_id, RenderBuffers& buffers,
                   double near_m = kNearPlaneM);

}  // namespace afford
