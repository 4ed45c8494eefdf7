#pragma once
// PNG bytes of an OpenCV image (8-bit colour or grey, 16-bit grey), for pictures and frames;
// and a fast reader for the one kind depth frames come as.

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"

namespace afford {

// INTERNAL when OpenCV cannot encode the image (it throws or fails silently: both caught).
absl::StatusOr<std::string> EncodePng(const cv::Mat& image);

struct Gray16Image {
  int width_px = 0;
  int height_px = 0;
  std::vector<uint16_t> pixels;  // row-major, host byte order
};

// A 16-bit greyscale, non-interlaced PNG (how depth frames are sent: OpenCV, ROS's
// compressed_depth_image_transport), inflated by libdeflate, which inflates several times
// faster than the zlib inside OpenCV's libpng (decoding is on every frame's path).
// std::nullopt for a PNG of any other kind (colour, 8-bit, interlaced: cv::imdecode reads
// those); INVALID_ARGUMENT, saying what is wrong, for bytes that are not a whole valid PNG
// (a critical chunk's CRC, the compressed data, a side longer than `max_side_px`).
absl::StatusOr<std::optional<Gray16Image>> DecodeGray16Png(std::string_view bytes, int max_side_px);

// The width and height a PNG's header declares, read without decoding (nothing is checked but
// the signature and the header's place); std::nullopt for bytes that are not a PNG.
std::optional<std::pair<uint32_t, uint32_t>> PngSize(std::string_view bytes);

}  // namespace afford
