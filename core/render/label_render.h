#pragma once
// Part-label images (paper 001 §4.4): posed, labelled models drawn into a camera, one label
// per pixel, nearer surfaces winning. Two ways: the paper's (project every vertex, far to
// near: holes where the mesh is coarser than the pixels) and triangle rasterisation with a
// z-buffer (no holes).

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"
#include "core/render/rasterizer.h"

namespace afford {

struct LabelledModel {
  const TriangleMesh* mesh = nullptr;
  const std::vector<PartLabel>* labels = nullptr;  // one per vertex; empty: all None
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
};

enum class LabelRenderMode { kRasterize, kPointProjection };

struct LabelImage {
  int width_px = 0, height_px = 0;
  std::vector<PartLabel> labels;  // row-major; Background where no model is
  std::vector<int16_t> object;    // index into the models; -1 where none
  PartLabel At(int x, int y) const { return labels[static_cast<size_t>(y) * width_px + x]; }
};

LabelImage RenderLabelImage(const std::vector<LabelledModel>& models, const CameraModel& camera,
                            LabelRenderMode mode);

// The label of the surface point seen at pixel (x, y) on `face` at `depth_m`: that of the
// face's corner nearest to the point (so label borders run through triangles, not along
// their edges). `object_from_camera` is the model's pose inverted.
PartLabel LabelAtPixel(const TriangleMesh& mesh, const std::vector<PartLabel>& labels,
                       const Eigen::Isometry3d& object_from_camera, const CameraModel& camera,
                       int x, int y, float depth_m, int face);

// Intersection over union per label, pixels pooled over every image pair added (paper 001
// Table 3; `affordctl eval segmentation` counts the same way on PNG files).
class LabelIou {
 public:
  // `predicted` and `truth` must have the same size.
  void Add(const LabelImage& predicted, const LabelImage& truth);
  // NaN for a label in neither set.
  double Of(PartLabel label) const;
  // Over the labels present in either set, Background included.
  double Mean() const;

 private:
  std::array<int64_t, kPartLabelCount> intersection_{}, union_{};
};

// PNG in the paper's palette (RGB), and 8-bit grey PNG of label indices 0..9.
absl::StatusOr<std::string> EncodeLabelPalettePng(const LabelImage& image);
absl::StatusOr<std::string> EncodeLabelIndexPng(const LabelImage& image);

}  // namespace afford
