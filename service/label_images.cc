#include "service/label_images.h"

#include <cmath>
#include <memory>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace afford {

absl::StatusOr<LabelImagePngs> RenderModelLabels(ModelMeshes& meshes,
                                                 const LabelImageRequest& request) {
  std::vector<std::shared_ptr<const StoredMesh>> held;
  std::vector<LabelledModel> models;
  for (const PosedModelName& posed : request.models) {
    ASSIGN_OR_RETURN(std::shared_ptr<const StoredMesh> mesh, meshes.Get(posed.model));
    models.push_back({&mesh->mesh, &mesh->part_labels, posed.camera_from_object});
    held.push_back(std::move(mesh));
  }
  return RenderLabelPngs(models, request.camera, request.mode);
}

absl::StatusOr<LabelImagePngs> RenderLabelPngs(const std::vector<LabelledModel>& models,
                                               const CameraModel& camera, LabelRenderMode mode) {
  if (!(camera.fx_px > 0) || !(camera.fy_px > 0) || !std::isfinite(camera.cx_px) ||
      !std::isfinite(camera.cy_px)) {
    return absl::InvalidArgumentError(
        absl::StrCat("camera intrinsics need fx_px > 0 and fy_px > 0; got fx_px ", camera.fx_px,
                     ", fy_px ", camera.fy_px));
  }
  if (camera.width_px < 1 || camera.height_px < 1 || camera.width_px > 4096 ||
      camera.height_px > 4096) {
    return absl::InvalidArgumentError(absl::StrCat("label image size ", camera.width_px, "x",
                                                   camera.height_px,
                                                   " is outside 1..4096 pixels per side"));
  }
  LabelImagePngs out;
  out.image = RenderLabelImage(models, camera, mode);
  ASSIGN_OR_RETURN(out.palette_png, EncodeLabelPalettePng(out.image));
  ASSIGN_OR_RETURN(out.index_png, EncodeLabelIndexPng(out.image));
  return out;
}

}  // namespace afford
