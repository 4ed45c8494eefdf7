#pragma once
// PNG bytes of an OpenCV image (8-bit colour or grey, 16-bit grey), for pictures and frames.

#include <string>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"

namespace afford {

// INTERNAL when OpenCV cannot encode the image (it throws or fails silently: both caught).
absl::StatusOr<std::string> EncodePng(const cv::Mat& image);

}  // namespace afford
