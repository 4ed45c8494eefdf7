#pragma once
// Part-label images of posed registered models (paper 001 §4.4), for RenderLabels, for
// Recognize's return_part_labels and for sequence annotation. Transport-free.

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/render/label_render.h"
#include "service/model_meshes.h"

namespace afford {

struct PosedModelName {
  std::string model;
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
};

struct LabelImageRequest {
  CameraModel camera = KinectCamera();
  std::vector<PosedModelName> models;
  LabelRenderMode mode = LabelRenderMode::kRasterize;
};

struct LabelImagePngs {
  LabelImage image;
  std::string palette_png;  // RGB in the paper's palette
  std::string index_png;    // 8-bit label indices
};

// INVALID_ARGUMENT for a camera without positive focal lengths or a size outside 1..4096
// pixels; NOT_FOUND for an unknown model. Models without part labels are drawn as None.
absl::StatusOr<LabelImagePngs> RenderModelLabels(ModelMeshes& meshes,
                                                 const LabelImageRequest& request);

// The same for meshes the caller already holds (e.g. for every frame of a sequence).
absl::StatusOr<LabelImagePngs> RenderLabelPngs(const std::vector<LabelledModel>& models,
                                               const CameraModel& camera, LabelRenderMode mode);

}  // namespace afford
