#include "core/frames/png.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <libdeflate.h>

#include <cstdint>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;

constexpr int kMaxSide = 8192;

cv::Mat RandomDepth(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  cv::Mat image(height, width, CV_16UC1);
  // Smooth rows with holes and jumps, as depth is, so that every filter finds something to do.
  for (int y = 0; y < height; ++y) {
    int value = 800 + static_cast<int>(rng() % 400);
    for (int x = 0; x < width; ++x) {
      value = std::clamp(value + static_cast<int>(rng() % 7) - 3, 1, 65535);
      const uint32_t event = rng() % 50;
      image.at<uint16_t>(y, x) = event == 0 ? 0 : event == 1 ? 65535 : static_cast<uint16_t>(value);
    }
  }
  return image;
}

std::string Encoded(const cv::Mat& image, const std::vector<int>& params = {}) {
  std::vector<uchar> png;
  EXPECT_TRUE(cv::imencode(".png", image, png, params));
  return std::string(png.begin(), png.end());
}

cv::Mat OpenCvDecoded(const std::string& png) {
  return cv::imdecode(
      cv::Mat(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data())),
      cv::IMREAD_UNCHANGED);
}

void Put32(std::string& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out.push_back(static_cast<char>((v >> shift) & 0xff));
}

void PutChunk(std::string& out, const std::string& type, const std::string& data) {
  Put32(out, static_cast<uint32_t>(data.size()));
  const std::string typed = type + data;
  out += typed;
  Put32(out, libdeflate_crc32(0, typed.data(), typed.size()));
}

std::string Header(uint32_t width, uint32_t height, int depth, int colour, int interlace) {
  std::string ihdr;
  Put32(ihdr, width);
  Put32(ihdr, height);
  ihdr += {static_cast<char>(depth), static_cast<char>(colour), 0, 0, static_cast<char>(interlace)};
  return ihdr;
}

// A PNG written by hand, row y filtered with filter y % 5 (every filter of the specification,
// each after every other), its image data split over two IDAT chunks.
std::string WithEveryFilter(const cv::Mat& image) {
  const size_t line = static_cast<size_t>(image.cols) * 2;
  std::vector<unsigned char> raw(line), previous(line, 0), filtered;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      raw[2 * x] = static_cast<unsigned char>(image.at<uint16_t>(y, x) >> 8);
      raw[2 * x + 1] = static_cast<unsigned char>(image.at<uint16_t>(y, x) & 0xff);
    }
    const int filter = y % 5;
    filtered.push_back(static_cast<unsigned char>(filter));
    for (size_t i = 0; i < line; ++i) {
      const int a = i >= 2 ? raw[i - 2] : 0, b = previous[i], c = i >= 2 ? previous[i - 2] : 0;
      const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
      const int paeth = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      const int predicted[5] = {0, a, b, (a + b) / 2, paeth};
      filtered.push_back(static_cast<unsigned char>(raw[i] - predicted[filter]));
    }
    previous = raw;
  }
  libdeflate_compressor* deflater = libdeflate_alloc_compressor(6);
  std::string compressed(libdeflate_zlib_compress_bound(deflater, filtered.size()), '\0');
  compressed.resize(libdeflate_zlib_compress(deflater, filtered.data(), filtered.size(),
                                             compressed.data(), compressed.size()));
  libdeflate_free_compressor(deflater);
  std::string png("\x89PNG\r\n\x1a\n", 8);
  PutChunk(png, "IHDR", Header(image.cols, image.rows, 16, 0, 0));
  PutChunk(png, "tEXt", std::string("Comment\0hand made", 17));
  PutChunk(png, "IDAT", compressed.substr(0, compressed.size() / 2));
  PutChunk(png, "IDAT", compressed.substr(compressed.size() / 2));
  PutChunk(png, "IEND", "");
  return png;
}

void ExpectSamePixels(const Gray16Image& ours, const cv::Mat& expected) {
  ASSERT_EQ(ours.width_px, expected.cols);
  ASSERT_EQ(ours.height_px, expected.rows);
  int differing = 0;
  for (int y = 0; y < expected.rows; ++y) {
    for (int x = 0; x < expected.cols; ++x) {
      differing +=
          ours.pixels[static_cast<size_t>(y) * ours.width_px + x] != expected.at<uint16_t>(y, x);
    }
  }
  EXPECT_EQ(differing, 0);
}

TEST(DecodeGray16PngTest, ReadsWhatOpenCvWritesAtEveryStrategy) {
  const cv::Mat image = RandomDepth(97, 31, 1);
  for (const int strategy : {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED,
                             cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY, cv::IMWRITE_PNG_STRATEGY_RLE,
                             cv::IMWRITE_PNG_STRATEGY_FIXED}) {
    for (const int level : {0, 1, 9}) {
      SCOPED_TRACE(::testing::Message() << "strategy " << strategy << " level " << level);
      const std::string png =
          Encoded(image, {cv::IMWRITE_PNG_STRATEGY, strategy, cv::IMWRITE_PNG_COMPRESSION, level});
      const absl::StatusOr<std::optional<Gray16Image>> decoded = DecodeGray16Png(png, kMaxSide);
      ASSERT_THAT(decoded, IsOk());
      ASSERT_TRUE(decoded->has_value());
      ExpectSamePixels(**decoded, image);
    }
  }
}

TEST(DecodeGray16PngTest, UndoesEveryFilterAsOpenCvDoes) {
  const cv::Mat image = RandomDepth(64, 25, 2);
  const std::string png = WithEveryFilter(image);
  const cv::Mat opencv = OpenCvDecoded(png);
  ASSERT_EQ(opencv.type(), CV_16UC1);
  const absl::StatusOr<std::optional<Gray16Image>> decoded = DecodeGray16Png(png, kMaxSide);
  ASSERT_THAT(decoded, IsOk());
  ASSERT_TRUE(decoded->has_value());
  ExpectSamePixels(**decoded, opencv);
  ExpectSamePixels(**decoded, image);
}

TEST(DecodeGray16PngTest, LeavesOtherKindsToOpenCv) {
  const cv::Mat eight(5, 7, CV_8UC1, cv::Scalar(3));
  const cv::Mat colour16(5, 7, CV_16UC3, cv::Scalar(1, 2, 3));
  for (const cv::Mat& other : {eight, colour16}) {
    const absl::StatusOr<std::optional<Gray16Image>> decoded =
        DecodeGray16Png(Encoded(other), kMaxSide);
    ASSERT_THAT(decoded, IsOk());
    EXPECT_FALSE(decoded->has_value());
  }
  std::string interlaced("\x89PNG\r\n\x1a\n", 8);
  PutChunk(interlaced, "IHDR", Header(7, 5, 16, 0, 1));
  const absl::StatusOr<std::optional<Gray16Image>> decoded = DecodeGray16Png(interlaced, kMaxSide);
  ASSERT_THAT(decoded, IsOk());
  EXPECT_FALSE(decoded->has_value());
}

TEST(DecodeGray16PngTest, BrokenBytesSayWhatIsWrong) {
  const std::string png = Encoded(RandomDepth(40, 20, 3));
  EXPECT_THAT(DecodeGray16Png("not a png", kMaxSide),
              StatusIs(absl::StatusCode::kInvalidArgument, "no PNG signature"));
  EXPECT_THAT(DecodeGray16Png(png.substr(0, png.size() / 2), kMaxSide),
              StatusIs(absl::StatusCode::kInvalidArgument, "PNG ends inside a chunk"));
  // A flipped bit in the image data: its chunk's CRC no longer holds.
  std::string flipped = png;
  const size_t idat = flipped.find("IDAT");
  ASSERT_NE(idat, std::string::npos);
  flipped[idat + 20] = static_cast<char>(flipped[idat + 20] ^ 0x10);
  EXPECT_THAT(DecodeGray16Png(flipped, kMaxSide),
              StatusIs(absl::StatusCode::kInvalidArgument, "PNG chunk IDAT fails its CRC"));
  // Intact chunks whose data inflate to fewer rows than the header says.
  const cv::Mat short_image = RandomDepth(40, 19, 4);
  std::string lying = WithEveryFilter(short_image);
  const std::string taller = Header(40, 20, 16, 0, 0);
  std::string fixed("\x89PNG\r\n\x1a\n", 8);
  PutChunk(fixed, "IHDR", taller);
  fixed += lying.substr(8 + 12 + 13);  // the hand-made PNG's chunks after its header
  EXPECT_THAT(
      DecodeGray16Png(fixed, kMaxSide),
      StatusIs(absl::StatusCode::kInvalidArgument, "does not inflate to 40x20 16-bit pixels"));
  std::string claims_more("\x89PNG\r\n\x1a\n", 8);
  PutChunk(claims_more, "IHDR", Header(4000, 4000, 16, 0, 0));
  PutChunk(claims_more, "IDAT", std::string(20, 'x'));
  PutChunk(claims_more, "IEND", "");
  EXPECT_THAT(DecodeGray16Png(claims_more, kMaxSide),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "PNG image data of 20 bytes cannot hold 4000x4000 16-bit pixels"));
  std::string huge("\x89PNG\r\n\x1a\n", 8);
  PutChunk(huge, "IHDR", Header(9000, 2, 16, 0, 0));
  EXPECT_THAT(DecodeGray16Png(huge, kMaxSide), StatusIs(absl::StatusCode::kInvalidArgument,
                                                        "PNG is 9000x2 pixels; sides of 1..8192"));
  // Of every kind: an 8-bit colour PNG claiming 100,000 x 100,000 pixels is refused in these
  // words, not left to OpenCV's assertion.
  std::string bomb("\x89PNG\r\n\x1a\n", 8);
  PutChunk(bomb, "IHDR", Header(100000, 100000, 8, 2, 0));
  PutChunk(bomb, "IEND", "");
  EXPECT_THAT(DecodeGray16Png(bomb, kMaxSide),
              StatusIs(absl::StatusCode::kInvalidArgument, "PNG is 100000x100000 pixels"));
}

TEST(PngSizeTest, ReadsTheDeclaredSizeWithoutDecoding) {
  std::string bomb("\x89PNG\r\n\x1a\n", 8);
  PutChunk(bomb, "IHDR", Header(100000, 70000, 8, 2, 0));
  ASSERT_TRUE(PngSize(bomb).has_value());
  EXPECT_EQ(PngSize(bomb)->first, 100000u);
  EXPECT_EQ(PngSize(bomb)->second, 70000u);
  EXPECT_EQ(PngSize(Encoded(RandomDepth(40, 20, 3)))->first, 40u);
  EXPECT_FALSE(PngSize("not a png at all, just words").has_value());
}

}  // namespace
}  // namespace afford
