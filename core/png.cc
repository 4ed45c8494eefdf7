#include "core/png.h"

#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"

namespace afford {

absl::StatusOr<std::string> EncodePng(const cv::Mat& image) {
  std::vector<uchar> png;
  try {
    if (!cv::imencode(".png", image, png)) return absl::InternalError("PNG encoding failed");
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("PNG encoding failed: ", e.what()));
  }
  return std::string(png.begin(), png.end());
}

}  // namespace afford
