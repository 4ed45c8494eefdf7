#include "core/render/pose_render.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/frames/png.h"
#include "core/render/label_render.h"
#include "core/render/rasterizer.h"

namespace afford {

absl::StatusOr<std::string> RenderStablePosePng(const TriangleMesh& mesh, const StablePose& pose,
                                                const PoseRenderOptions& options) {
  if (options.width_px < 64 || options.width_px > 4096 || options.height_px < 64 ||
      options.height_px > 4096) {
    return absl::InvalidArgumentError(absl::StrCat("image size ", options.width_px, "x",
                                                   options.height_px,
                                                   " is outside 64..4096 pixels per side"));
  }
  TriangleMesh posed = mesh;
  for (Eigen::Vector3d& v : posed.vertices) v = pose.table_from_model * v;
  const BoundingBox box = ComputeBoundingBox(posed.vertices);
  const double radius = std::max(0.5 * box.Diagonal(), 1e-3);
  const Eigen::Vector3d target = 0.5 * (box.min + box.max);

  // Camera on a ray 35 degrees above the table, looking at the model's centre.
  CameraModel camera;
  camera.width_px = options.width_px;
  camera.height_px = options.height_px;
  camera.fx_px = camera.fy_px = 0.9 * std::min(options.width_px, options.height_px);
  camera.cx_px = 0.5 * options.width_px;
  camera.cy_px = 0.5 * options.height_px;
  const double distance = 2.6 * radius;
  const double elevation = 35.0 * M_PI / 180.0, azimuth = -60.0 * M_PI / 180.0;
  const Eigen::Vector3d eye =
      target + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                          std::cos(elevation) * std::sin(azimuth),
                                          std::sin(elevation));
  const Eigen::Isometry3d camera_from_world = CameraLookingAt(eye, target);
  const Eigen::Isometry3d world_from_camera = camera_from_world.inverse();
  const double near_m = 1e-4;  // the table reaches below the camera's feet

  // The table: a square around the model at z = 0, drawn as object 1.
  const double half = 3.0 * radius;
  TriangleMesh table;
  table.vertices = {{-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0}};
  table.faces = {{0, 1, 2}, {0, 2, 3}};

  RenderBuffers buffers;
  buffers.Reset(camera.width_px, camera.height_px);
  RasterizeMesh(table, camera_from_world, camera, 1, buffers, near_m);
  RasterizeMesh(posed, camera_from_world, camera, 0, buffers, near_m);

  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.5, 1.0).normalized();
  cv::Mat image(camera.height_px, camera.width_px, CV_8UC3, cv::Scalar(245, 240, 235));
  for (int y = 0; y < camera.height_px; ++y) {
    for (int x = 0; x < camera.width_px; ++x) {
      const size_t i = buffers.Index(x, y);
      if (buffers.object[i] < 0) continue;
      cv::Vec3b& pixel = image.at<cv::Vec3b>(y, x);
      if (buffers.object[i] == 1) {
        // Back-project to find the table point, for a 10 cm grid.
        const double z = buffers.depth_m[i];
        const Eigen::Vector3d in_camera((x + 0.5 - camera.cx_px) / camera.fx_px * z,
                                        (y + 0.5 - camera.cy_px) / camera.fy_px * z, z);
        const Eigen::Vector3d w = world_from_camera * in_camera;
        const bool line = std::abs(std::remainder(w.x(), 0.1)) < 0.002 ||
                          std::abs(std::remainder(w.y(), 0.1)) < 0.002;
        pixel = line ? cv::Vec3b(150, 150, 150) : cv::Vec3b(205, 205, 205);
        continue;
      }
      Eigen::Vector3d normal = posed.FaceNormal(buffers.face[i]);
      // Open meshes show their back faces: light them as if they faced the camera.
      if (normal.dot(eye - posed.vertices[posed.faces[buffers.face[i]][0]]) < 0) normal = -normal;
      const double shade = 0.25 + 0.75 * std::max(0.0, normal.dot(light));
      if (options.part_labels != nullptr) {
        const Rgb c =
            PartLabelColour(LabelAtPixel(posed, *options.part_labels, world_from_camera, camera, x,
                                         y, buffers.depth_m[i], buffers.face[i]));
        // Lighter shading than the plain model: the palette must stay recognisable.
        const double s = 0.55 + 0.45 * shade;
        pixel = cv::Vec3b(static_cast<uchar>(c.b * s), static_cast<uchar>(c.g * s),
                          static_cast<uchar>(c.r * s));
        continue;
      }
      pixel = cv::Vec3b(static_cast<uchar>(230 * shade), static_cast<uchar>(160 * shade),
                        static_cast<uchar>(70 * shade));  // BGR: a steel blue
    }
  }
  if (!options.caption.empty()) {
    cv::putText(image, options.caption, cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  }
  return EncodePng(image);
}

}  // namespace afford
