#include "core/render/label_render.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <opencv2/core.hpp>

#include "core/frames/png.h"

namespace afford {

PartLabel LabelAtPixel(const TriangleMesh& mesh, const std::vector<PartLabel>& labels,
                       const Eigen::Isometry3d& object_from_camera, const CameraModel& camera,
                       int x, int y, float depth_m, int face) {
  if (labels.empty()) return PartLabel::kNone;
  const Eigen::Vector3i& tri = mesh.faces[face];
  const Eigen::Vector3d seen((x + 0.5 - camera.cx_px) / camera.fx_px * depth_m,
                             (y + 0.5 - camera.cy_px) / camera.fy_px * depth_m, depth_m);
  const Eigen::Vector3d p = object_from_camera * seen;
  // Barycentric weights of the point projected into the triangle's plane.
  const Eigen::Vector3d a = mesh.vertices[tri[0]], b = mesh.vertices[tri[1]],
                        c = mesh.vertices[tri[2]];
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double nn = n.squaredNorm();
  int best = 0;
  if (nn > 0) {
    const double w[3] = {(c - b).cross(p - b).dot(n) / nn, (a - c).cross(p - c).dot(n) / nn,
                         (b - a).cross(p - a).dot(n) / nn};
    best = static_cast<int>(std::max_element(w, w + 3) - w);
  }
  return labels[tri[best]];
}

namespace {

LabelImage EmptyImage(const CameraModel& camera) {
  LabelImage image;
  image.width_px = camera.width_px;
  image.height_px = camera.height_px;
  const size_t n = static_cast<size_t>(camera.width_px) * camera.height_px;
  image.labels.assign(n, PartLabel::kBackground);
  image.object.assign(n, -1);
  return image;
}

LabelImage Rasterize(const std::vector<LabelledModel>& models, const CameraModel& camera) {
  RenderBuffers buffers;
  buffers.Reset(camera.width_px, camera.height_px);
  for (size_t m = 0; m < models.size(); ++m) {
    RasterizeMesh(*models[m].mesh, models[m].camera_from_object, camera, static_cast<int>(m),
                  buffers);
  }
  std::vector<Eigen::Isometry3d> object_from_camera;
  for (const LabelledModel& m : models)
    object_from_camera.push_back(m.camera_from_object.inverse());
  LabelImage image = EmptyImage(camera);
  const std::vector<PartLabel> none;
  for (int y = 0; y < camera.height_px; ++y) {
    for (int x = 0; x < camera.width_px; ++x) {
      const size_t i = buffers.Index(x, y);
      const int m = buffers.object[i];
      if (m < 0) continue;
      image.labels[i] =
          LabelAtPixel(*models[m].mesh, models[m].labels ? *models[m].labels : none,
                       object_from_camera[m], camera, x, y, buffers.depth_m[i], buffers.face[i]);
      image.object[i] = static_cast<int16_t>(m);
    }
  }
  return image;
}

// The paper's way: every vertex of every model, sorted by depth, drawn far to near.
LabelImage ProjectPoints(const std::vector<LabelledModel>& models, const CameraModel& camera) {
  struct Splat {
    float depth_m;
    int32_t pixel;
    int16_t object;
    PartLabel label;
  };
  std::vector<Splat> splats;
  for (size_t m = 0; m < models.size(); ++m) {
    const TriangleMesh& mesh = *models[m].mesh;
    const std::vector<PartLabel>* labels = models[m].labels;
    for (size_t v = 0; v < mesh.vertices.size(); ++v) {
      const Eigen::Vector3d p = models[m].camera_from_object * mesh.vertices[v];
      if (p.z() < kNearPlaneM) continue;
      const int x = static_cast<int>(std::floor(camera.fx_px * p.x() / p.z() + camera.cx_px));
      const int y = static_cast<int>(std::floor(camera.fy_px * p.y() / p.z() + camera.cy_px));
      if (x < 0 || y < 0 || x >= camera.width_px || y >= camera.height_px) continue;
      const PartLabel label =
          labels != nullptr && !labels->empty() ? (*labels)[v] : PartLabel::kNone;
      splats.push_back(
          {static_cast<float>(p.z()), y * camera.width_px + x, static_cast<int16_t>(m), label});
    }
  }
  std::sort(splats.begin(), splats.end(),
            [](const Splat& a, const Splat& b) { return a.depth_m > b.depth_m; });
  LabelImage image = EmptyImage(camera);
  for (const Splat& s : splats) {
    image.labels[s.pixel] = s.label;
    image.object[s.pixel] = s.object;
  }
  return image;
}

}  // namespace

LabelImage RenderLabelImage(const std::vector<LabelledModel>& models, const CameraModel& camera,
                            LabelRenderMode mode) {
  return mode == LabelRenderMode::kRasterize ? Rasterize(models, camera)
                                             : ProjectPoints(models, camera);
}

void LabelIou::Add(const LabelImage& predicted, const LabelImage& truth) {
  assert(predicted.labels.size() == truth.labels.size());
  for (size_t i = 0; i < truth.labels.size(); ++i) {
    const int p = static_cast<int>(predicted.labels[i]), t = static_cast<int>(truth.labels[i]);
    ++union_[t];
    if (p == t) {
      ++intersection_[t];
    } else {
      ++union_[p];
    }
  }
}

double LabelIou::Of(PartLabel label) const {
  const int l = static_cast<int>(label);
  return union_[l] == 0 ? NAN : static_cast<double>(intersection_[l]) / union_[l];
}

double LabelIou::Mean() const {
  double sum = 0;
  int present = 0;
  for (int l = 0; l < kPartLabelCount; ++l) {
    if (union_[l] == 0) continue;
    sum += Of(static_cast<PartLabel>(l));
    ++present;
  }
  return present ? sum / present : NAN;
}

absl::StatusOr<std::string> EncodeLabelPalettePng(const LabelImage& image) {
  cv::Mat bgr(image.height_px, image.width_px, CV_8UC3);
  for (int y = 0; y < image.height_px; ++y) {
    for (int x = 0; x < image.width_px; ++x) {
      const Rgb c = PartLabelColour(image.At(x, y));
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(c.b, c.g, c.r);
    }
  }
  return EncodePng(bgr);
}

absl::StatusOr<std::string> EncodeLabelIndexPng(const LabelImage& image) {
  cv::Mat grey(image.height_px, image.width_px, CV_8UC1);
  for (int y = 0; y < image.height_px; ++y) {
    for (int x = 0; x < image.width_px; ++x) {
      grey.at<uchar>(y, x) = static_cast<uchar>(image.At(x, y));
    }
  }
  return EncodePng(grey);
}

}  // namespace afford
