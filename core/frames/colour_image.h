#pragma once
// A frame's colour image, decoded and checked against the depth's size.

#include <cstdint>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/part_labels.h"

namespace afford {

struct ColourImage {
  int width_px = 0;
  int height_px = 0;
  std::vector<Rgb> pixels;  // row-major
  const Rgb& At(int x, int y) const { return pixels[static_cast<size_t>(y) * width_px + x]; }
};

// A frame's colour image (PNG, or any format OpenCV reads) of exactly `width_px` x `height_px`
// (the depth's size). INVALID_ARGUMENT, naming both sizes, for another size (read from a PNG's
// header before anything is decoded, so a header claiming 100,000 x 100,000 pixels costs
// nothing) or for bytes that do not decode.
absl::StatusOr<ColourImage> DecodeColourImage(std::string_view bytes, int width_px, int height_px);

}  // namespace afford
