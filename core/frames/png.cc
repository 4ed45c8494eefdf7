#include "core/frames/png.h"

#include <libdeflate.h>

#include <cstdlib>
#include <cstring>
#include <memory>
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

namespace {

constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

uint32_t BigEndian32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return uint32_t{u[0]} << 24 | uint32_t{u[1]} << 16 | uint32_t{u[2]} << 8 | u[3];
}

// The Paeth predictor of the PNG specification (section 9.4).
int Paeth(int left, int up, int up_left) {
  const int p = left + up - up_left;
  const int pa = std::abs(p - left), pb = std::abs(p - up), pc = std::abs(p - up_left);
  if (pa <= pb && pa <= pc) return left;
  return pb <= pc ? up : up_left;
}

// Undoes one scanline's filter in place; `previous` is the unfiltered line above (zeros for
// the first). Two bytes a pixel.
bool Unfilter(int filter, unsigned char* line, const unsigned char* previous, size_t bytes) {
  constexpr size_t kBpp = 2;
  switch (filter) {
    case 0:
      return true;
    case 1:
      for (size_t i = kBpp; i < bytes; ++i)
        line[i] = static_cast<unsigned char>(line[i] + line[i - kBpp]);
      return true;
    case 2:
      for (size_t i = 0; i < bytes; ++i)
        line[i] = static_cast<unsigned char>(line[i] + previous[i]);
      return true;
    case 3:
      for (size_t i = 0; i < bytes; ++i) {
        const int left = i >= kBpp ? line[i - kBpp] : 0;
        line[i] = static_cast<unsigned char>(line[i] + ((left + previous[i]) >> 1));
      }
      return true;
    case 4:
      for (size_t i = 0; i < bytes; ++i) {
        const int left = i >= kBpp ? line[i - kBpp] : 0,
                  up_left = i >= kBpp ? previous[i - kBpp] : 0;
        line[i] = static_cast<unsigned char>(line[i] + Paeth(left, previous[i], up_left));
      }
      return true;
    default:
      return false;
  }
}

}  // namespace

absl::StatusOr<std::optional<Gray16Image>> DecodeGray16Png(std::string_view bytes,
                                                           int max_side_px) {
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kSignature, 8) != 0) {
    return absl::InvalidArgumentError("no PNG signature");
  }
  Gray16Image image;
  std::string compressed;  // the IDAT chunks' data, joined
  bool header = false, end = false;
  for (size_t at = 8; !end;) {
    if (bytes.size() - at < 12) return absl::InvalidArgumentError("PNG ends inside a chunk");
    const uint32_t length = BigEndian32(bytes.data() + at);
    if (length > bytes.size() - at - 12)
      return absl::InvalidArgumentError("PNG ends inside a chunk");
    const std::string_view type = bytes.substr(at + 4, 4);
    const char* data = bytes.data() + at + 8;
    // Critical chunks (upper-case first letter) must be intact; ancillary ones are skipped
    // unread, as libpng does by default.
    const bool critical = (type[0] & 0x20) == 0;
    if (critical &&
        libdeflate_crc32(0, bytes.data() + at + 4, length + 4) != BigEndian32(data + length)) {
      return absl::InvalidArgumentError(
          absl::StrCat("PNG chunk ", std::string(type), " fails its CRC"));
    }
    if (type == "IHDR") {
      if (length != 13) return absl::InvalidArgumentError("PNG header is not 13 bytes");
      const uint32_t width = BigEndian32(data), height = BigEndian32(data + 4);
      const int depth = static_cast<unsigned char>(data[8]),
                colour = static_cast<unsigned char>(data[9]);
      const int interlace = static_cast<unsigned char>(data[12]);
      // The size first, for every kind: a PNG of another kind goes to cv::imdecode, which
      // would refuse a huge header only with its own assertion text.
      if (width == 0 || height == 0 || width > static_cast<uint32_t>(max_side_px) ||
          height > static_cast<uint32_t>(max_side_px)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "PNG is ", width, "x", height, " pixels; sides of 1..", max_side_px, " are read"));
      }
      if (depth != 16 || colour != 0 || interlace != 0) return std::optional<Gray16Image>();
      image.width_px = static_cast<int>(width);
      image.height_px = static_cast<int>(height);
      header = true;
    } else if (!header) {
      return absl::InvalidArgumentError("PNG does not start with its header");
    } else if (type == "IDAT") {
      compressed.append(data, length);
    } else if (type == "IEND") {
      end = true;
    } else if (critical) {
      return absl::InvalidArgumentError(
          absl::StrCat("PNG has an unknown critical chunk ", std::string(type)));
    }
    at += 12 + length;
  }
  const size_t line_bytes = static_cast<size_t>(image.width_px) * 2;
  const size_t filtered_bytes = (line_bytes + 1) * image.height_px;
  // Deflate expands at most 1032 times: a header claiming more than the data can hold is
  // refused before the image is allocated.
  if (filtered_bytes / 1032 > compressed.size()) {
    return absl::InvalidArgumentError(absl::StrCat("PNG image data of ", compressed.size(),
                                                   " bytes cannot hold ", image.width_px, "x",
                                                   image.height_px, " 16-bit pixels"));
  }
  std::vector<unsigned char> filtered(filtered_bytes);
  const std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> inflater(
      libdeflate_alloc_decompressor(), libdeflate_free_decompressor);
  if (inflater == nullptr) return absl::ResourceExhaustedError("no memory for a PNG inflater");
  // Exactly the filtered image, no byte more or less.
  if (libdeflate_zlib_decompress(inflater.get(), compressed.data(), compressed.size(),
                                 filtered.data(), filtered.size(), nullptr) != LIBDEFLATE_SUCCESS) {
    return absl::InvalidArgumentError(absl::StrCat("PNG image data does not inflate to ",
                                                   image.width_px, "x", image.height_px,
                                                   " 16-bit pixels"));
  }
  image.pixels.resize(static_cast<size_t>(image.width_px) * image.height_px);
  const std::vector<unsigned char> zeros(line_bytes, 0);
  const unsigned char* previous = zeros.data();
  for (int y = 0; y < image.height_px; ++y) {
    unsigned char* line = filtered.data() + y * (line_bytes + 1);
    if (!Unfilter(line[0], line + 1, previous, line_bytes)) {
      return absl::InvalidArgumentError(
          absl::StrCat("PNG row ", y, " has unknown filter ", int{line[0]}));
    }
    uint16_t* out = image.pixels.data() + static_cast<size_t>(y) * image.width_px;
    for (int x = 0; x < image.width_px; ++x)
      out[x] = static_cast<uint16_t>(line[1 + 2 * x] << 8 | line[2 + 2 * x]);
    previous = line + 1;
  }
  return std::optional<Gray16Image>(std::move(image));
}

std::optional<std::pair<uint32_t, uint32_t>> PngSize(std::string_view bytes) {
  // The signature, then the IHDR chunk: length, type, width and height (big-endian).
  if (bytes.size() < 24 || std::memcmp(bytes.data(), kSignature, 8) != 0 ||
      bytes.substr(12, 4) != "IHDR") {
    return std::nullopt;
  }
  return std::make_pair(BigEndian32(bytes.data() + 16), BigEndian32(bytes.data() + 20));
}

}  // namespace afford
