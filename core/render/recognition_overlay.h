#pragma once
// The picture of a recognised frame (like paper 000's Fig. 9): the frame (its colour image,
// or the depth shaded), each recognised model drawn in its pose, its name, and its
// affordances, the available ones in green and the hidden ones in orange; objects that no
// model explains in grey.

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/frames/depth_frame.h"
#include "core/geometry/mesh.h"

namespace afford {

struct OverlayObject {
  const TriangleMesh* mesh = nullptr;
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
  std::string title;                   // e.g. "mug 0.91  pose 2"
  std::vector<std::string> available;  // affordance names
  std::vector<std::string> hidden;
};

// An object no model explains: its pixels (row-major indices) are drawn grey, with `title`.
struct OverlayUnknown {
  std::vector<int> pixels;
  std::string title;  // e.g. "unknown (like mug 0.52)"
};

// PNG bytes. `rgb_png` may be empty (then the depth is drawn) or a colour image of the frame's
// size; INVALID_ARGUMENT for one that does not decode or has another size.
absl::StatusOr<std::string> RenderRecognitionOverlay(
    const DepthImage& depth, const CameraModel& camera, const std::string& rgb_png,
    const std::vector<OverlayObject>& objects, const std::vector<OverlayUnknown>& unknown = {});

}  // namespace afford
