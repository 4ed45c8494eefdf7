#pragma once
// The picture of a recognised frame (like paper 000's Fig. 9): the frame (its colour image,
// or the depth shaded), each recognised model drawn in its pose, its name, and its
// affordances, the available ones in green and the hidden ones in orange.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "absl/status/statusor.h"
#include "core/frames/depth_frame.h"
#include "core/geometry/mesh.h"

namespace afford {

struct OverlayObject {
  const TriangleMesh* mesh = nullptr;
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
  std::string title;                     // e.g. "mug 0.91  pose 2"
  std::vector<std::string> available;    // affordance names
  std::vector<std::string> hidden;
};

// PNG bytes. `rgb_png` may be empty (then the depth is drawn) or a colour image of the frame's
// size; INVALID_ARGUMENT for one that does not decode or has another size.
absl::StatusOr<std::string> RenderRecognitionOverlay(const DepthImage& depth,
                                                     const CameraModel& camera,
                                                     const std::string& rgb_png,
                                                     const std::vector<OverlayObject>& objects);

}  // namespace afford
