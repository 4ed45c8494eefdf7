#include "core/frames/colour_image.h"

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "core/frames/png.h"

namespace afford {

absl::StatusOr<ColourImage> DecodeColourImage(std::string_view bytes, int width_px, int height_px) {
  auto wrong_size = [&](uint64_t width, uint64_t height) {
    return absl::InvalidArgumentError(absl::StrCat("the colour image is ", width, "x", height,
                                                   "; expected the depth's ", width_px, "x",
                                                   height_px));
  };
  if (const auto size = PngSize(bytes);
      size && (size->first != static_cast<uint32_t>(width_px) ||
               size->second != static_cast<uint32_t>(height_px))) {
    return wrong_size(size->first, size->second);
  }
  cv::Mat image;
  try {
    const std::vector<uchar> data(bytes.begin(), bytes.end());
    image = cv::imdecode(data, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) return absl::InvalidArgumentError("the frame's colour image does not decode");
  if (image.cols != width_px || image.rows != height_px) return wrong_size(image.cols, image.rows);
  ColourImage out{width_px, height_px, {}};
  out.pixels.reserve(static_cast<size_t>(width_px) * height_px);
  for (int y = 0; y < height_px; ++y) {
    for (int x = 0; x < width_px; ++x) {
      const cv::Vec3b& bgr = image.at<cv::Vec3b>(y, x);
      out.pixels.push_back({bgr[2], bgr[1], bgr[0]});
    }
  }
  return out;
}

}  // namespace afford
