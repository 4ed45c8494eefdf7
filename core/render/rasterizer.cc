#include "core/render/rasterizer.h"

#include <algorithm>
#include <cmath>

namespace afford {

void RenderBuffers::Reset(int width, int height) {
  width_px = width;
  height_px = height;
  const size_t n = static_cast<size_t>(width) * height;
  depth_m.assign(n, 0.0f);
  face.assign(n, -1);
  object.assign(n, -1);
}

void RasterizeMesh(const TriangleMesh& mesh, const Eigen::Isometry3d& camera_from_object,
                   const CameraModel& camera, int32_t object_id, RenderBuffers& buffers,
                   double near_m) {
  std::vector<Eigen::Vector3d> in_camera(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    in_camera[i] = camera_from_object * mesh.vertices[i];
  }
  const int w = buffers.width_px, h = buffers.height_px;
  for (int f = 0; f < static_cast<int>(mesh.faces.size()); ++f) {
    const Eigen::Vector3i& tri = mesh.faces[f];
    Eigen::Vector3d p[3];
    double inv_z[3];
    bool skip = false;
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d& v = in_camera[tri[c]];
      if (v.z() < near_m) {
        skip = true;
        break;
      }
      inv_z[c] = 1.0 / v.z();
      p[c] = Eigen::Vector3d(camera.fx_px * v.x() * inv_z[c] + camera.cx_px,
                             camera.fy_px * v.y() * inv_z[c] + camera.cy_px, 0);
    }
    if (skip) continue;
    const double area = (p[1].x() - p[0].x()) * (p[2].y() - p[0].y()) -
                        (p[1].y() - p[0].y()) * (p[2].x() - p[0].x());
    if (std::abs(area) < 1e-12) continue;
    // Pixel centres at integer + 0.5 coordinates are sampled.
    const int x0 =
        std::max(0, static_cast<int>(std::floor(std::min({p[0].x(), p[1].x(), p[2].x()}))));
    const int x1 =
        std::min(w - 1, static_cast<int>(std::ceil(std::max({p[0].x(), p[1].x(), p[2].x()}))));
    const int y0 =
        std::max(0, static_cast<int>(std::floor(std::min({p[0].y(), p[1].y(), p[2].y()}))));
    const int y1 =
        std::min(h - 1, static_cast<int>(std::ceil(std::max({p[0].y(), p[1].y(), p[2].y()}))));
    for (int y = y0; y <= y1; ++y) {
      const double py = y + 0.5;
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5;
        double b[3];
        for (int c = 0; c < 3; ++c) {
          const Eigen::Vector3d& a = p[(c + 1) % 3];
          const Eigen::Vector3d& d = p[(c + 2) % 3];
          b[c] = ((d.x() - a.x()) * (py - a.y()) - (d.y() - a.y()) * (px - a.x())) / area;
        }
        if (b[0] < 0 || b[1] < 0 || b[2] < 0) continue;
        // 1/z is affine in screen space, z is not.
        const double depth = 1.0 / (b[0] * inv_z[0] + b[1] * inv_z[1] + b[2] * inv_z[2]);
        const size_t i = buffers.Index(x, y);
        if (buffers.depth_m[i] == 0.0f || depth < buffers.depth_m[i]) {
          buffers.depth_m[i] = static_cast<float>(depth);
          buffers.face[i] = f;
          buffers.object[i] = object_id;
        }
      }
    }
  }
}

}  // namespace afford
