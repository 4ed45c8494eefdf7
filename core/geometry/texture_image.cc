#include "core/geometry/texture_image.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgcodecs.hpp>

namespace afford {

Rgb TextureImage::At(double u, double v) const {
  auto wrap = [](double t) { return t >= 0 && t <= 1 ? t : t - std::floor(t); };
  const int x = std::min(width - 1, static_cast<int>(wrap(u) * width));
  const int y = std::min(height - 1, static_cast<int>((1 - wrap(v)) * height));
  return texels[static_cast<size_t>(y) * width + x];
}

namespace {

// Width and height a PNG or JPEG declares, read without decoding; none for anything else, or
// a side beyond kMaxTextureSide.
std::optional<std::pair<int, int>> DeclaredImageSize(const unsigned char* p, size_t n) {
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto be16 = [&](size_t i) { return p[i] << 8 | p[i + 1]; };
  auto within = [](int w, int h) -> std::optional<std::pair<int, int>> {
    if (w <= 0 || h <= 0 || w > kMaxTextureSide || h > kMaxTextureSide) return std::nullopt;
    return std::make_pair(w, h);
  };
  if (n >= 24 && std::equal(kPng, kPng + 8, p)) {
    auto be32 = [&](size_t i) {
      return static_cast<int64_t>(p[i]) << 24 | p[i + 1] << 16 | p[i + 2] << 8 | p[i + 3];
    };
    if (be32(16) > kMaxTextureSide || be32(20) > kMaxTextureSide) return std::nullopt;
    return within(static_cast<int>(be32(16)), static_cast<int>(be32(20)));
  }
  if (n < 4 || p[0] != 0xFF || p[1] != 0xD8) return std::nullopt;
  // JPEG: the markers up to the first start of frame (SOF0..SOF15 but DHT, JPG and DAC).
  for (size_t i = 2; i + 9 < n;) {
    if (p[i] != 0xFF) return std::nullopt;
    const int marker = p[i + 1];
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC)
      return within(be16(i + 7), be16(i + 5));
    i += 2 + be16(i + 2);
  }
  return std::nullopt;
}

}  // namespace

std::optional<TextureImage> DecodeTextureImage(const unsigned char* bytes, size_t size) {
  const std::optional<std::pair<int, int>> declared = DeclaredImageSize(bytes, size);
  if (!declared) return std::nullopt;
  cv::Mat image;
  try {
    image = cv::imdecode(std::vector<uchar>(bytes, bytes + size), cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  if (image.empty() || image.cols != declared->first || image.rows != declared->second)
    return std::nullopt;
  TextureImage out;
  out.width = image.cols;
  out.height = image.rows;
  out.texels.reserve(static_cast<size_t>(image.cols) * image.rows);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b& c = image.at<cv::Vec3b>(y, x);
      out.texels.push_back({c[2], c[1], c[0]});
    }
  }
  return out;
}

}  // namespace afford
