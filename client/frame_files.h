#pragma once
// Depth frames from files, as a robot-side tool sends them: a 16-bit depth PNG (sent as it
// is), a 16-bit or 32-bit float TIFF, or an organised PCD cloud (its z becomes a float depth
// image; without intrinsics they are fitted to the cloud's points; its colours, where it has
// them, become the frame's colour image).

#include <optional>
#include <string>

#include "affordance/v1/affordance.pb.h"

namespace afford::client {

struct FrameFileOptions {
  std::optional<double> fx_px, fy_px, cx_px, cy_px;
  double depth_units_per_m = 1000;  // 16-bit files: metres = value / this
  std::string rgb_path;             // optional colour image, sent along (for the overlay)
  // A PCD cloud's own colours (`rgb` or `rgba`) are sent as its colour image unless rgb_path
  // gives one or this is false.
  bool pcd_colour = true;
};

// False with `error` saying what was expected for a file that is none of the above, a PNG or
// TIFF without the four intrinsics, or a PCD cloud that is not organised.
bool LoadDepthFrame(const std::string& path, const FrameFileOptions& options,
                    affordance::v1::DepthFrame* frame, std::string* error);

}  // namespace afford::client
