#include "core/frames/depth_frame.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>

#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;

CameraModel Kinect(int w = 4, int h = 3) {
  CameraModel c;
  c.width_px = w;
  c.height_px = h;
  c.fx_px = 525;
  c.fy_px = 525;
  c.cx_px = 1.5;
  c.cy_px = 1.0;
  return c;
}

std::string Bytes(const std::vector<uint16_t>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * 2);
}

TEST(DecodeDepthFrameTest, MillimetresAndOtherScales) {
  std::vector<uint16_t> mm(12, 0);
  mm[5] = 1234;
  const std::string data = Bytes(mm);
  EncodedDepthFrame frame{Kinect(), DepthEncoding::k16UC1, 1000, data};
  auto depth = DecodeDepthFrame(frame);
  ASSERT_THAT(depth, IsOk());
  EXPECT_EQ(depth->valid_pixels, 1);
  EXPECT_FLOAT_EQ(depth->At(1, 1), 1.234f);
  EXPECT_TRUE(std::isnan(depth->At(0, 0)));
  frame.depth_units_per_m = 5000;  // TUM
  EXPECT_FLOAT_EQ(DecodeDepthFrame(frame)->At(1, 1), 1234.0f / 5000);
}

TEST(DecodeDepthFrameTest, FloatMetresSkipNanAndNonPositive) {
  std::vector<float> m = {1.5f, NAN, -1, 0, INFINITY, 2, 2, 2, 2, 2, 2, 2};
  const std::string data(reinterpret_cast<const char*>(m.data()), m.size() * 4);
  auto depth = DecodeDepthFrame({Kinect(), DepthEncoding::k32FC1, 0, data});
  ASSERT_THAT(depth, IsOk());
  EXPECT_EQ(depth->valid_pixels, 8);
  EXPECT_FLOAT_EQ(depth->At(0, 0), 1.5f);
  EXPECT_TRUE(std::isnan(depth->At(2, 0)));
}

TEST(DecodeDepthFrameTest, Png16WithYcbVideoScale) {
  cv::Mat image(3, 4, CV_16UC1, cv::Scalar(0));
  image.at<uint16_t>(2, 3) = 10000;
  std::vector<uchar> png;
  cv::imencode(".png", image, png);
  const std::string data(png.begin(), png.end());
  auto depth = DecodeDepthFrame({Kinect(), DepthEncoding::kPng16, 10000, data});
  ASSERT_THAT(depth, IsOk());
  EXPECT_FLOAT_EQ(depth->At(3, 2), 1.0f);

  cv::Mat eight(3, 4, CV_8UC1, cv::Scalar(7));
  cv::imencode(".png", eight, png);
  EXPECT_THAT(DecodeDepthFrame(
                  {Kinect(), DepthEncoding::kPng16, 1000, std::string(png.begin(), png.end())}),
              StatusIs(absl::StatusCode::kInvalidArgument, "expected one 16-bit channel"));
  EXPECT_THAT(DecodeDepthFrame({Kinect(8, 3), DepthEncoding::kPng16, 10000, data}),
              StatusIs(absl::StatusCode::kInvalidArgument, "the request says 8x3"));
  EXPECT_THAT(DecodeDepthFrame({Kinect(), DepthEncoding::kPng16, 1000, "not a png"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "is not a PNG image"));
}

TEST(DecodeDepthFrameTest, MalformedFramesSayWhatWasExpected) {
  const std::string short_data(614399, '\0');
  EXPECT_THAT(DecodeDepthFrame({Kinect(640, 480), DepthEncoding::k16UC1, 1000, short_data}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "depth frame is 640x480 16UC1 but carries 614399 bytes; expected 614400"));
  const std::string data = Bytes(std::vector<uint16_t>(12, 1000));
  CameraModel zero = Kinect();
  zero.fx_px = 0;
  EXPECT_THAT(DecodeDepthFrame({zero, DepthEncoding::k16UC1, 1000, data}),
              StatusIs(absl::StatusCode::kInvalidArgument, "intrinsic fx is 0"));
  CameraModel nan = Kinect();
  nan.cy_px = NAN;
  EXPECT_THAT(DecodeDepthFrame({nan, DepthEncoding::k16UC1, 1000, data}),
              StatusIs(absl::StatusCode::kInvalidArgument, "intrinsic cy is not finite"));
  CameraModel other_resolution = Kinect(640, 480);
  other_resolution.cx_px = 2000;
  EXPECT_THAT(DecodeDepthFrame({other_resolution, DepthEncoding::k16UC1, 1000,
                                Bytes(std::vector<uint16_t>(640 * 480, 1000))}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "the principal point (cx 2000, cy 1) lies outside the 640 x 480 image"));
  CameraModel distorted = Kinect();
  distorted.distortion = {0.1, 0.2, 0.3};
  EXPECT_THAT(DecodeDepthFrame({distorted, DepthEncoding::k16UC1, 1000, data}),
              StatusIs(absl::StatusCode::kInvalidArgument, "distortion has 3 coefficients"));
  EXPECT_THAT(DecodeDepthFrame({Kinect(0, 3), DepthEncoding::k16UC1, 1000, data}),
              StatusIs(absl::StatusCode::kInvalidArgument, "0x3"));
  EXPECT_THAT(DecodeDepthFrame({Kinect(), DepthEncoding::k16UC1, -5, data}),
              StatusIs(absl::StatusCode::kInvalidArgument, "depth_units_per_m is -5"));
  EXPECT_THAT(DecodeDepthFrame(
                  {Kinect(), DepthEncoding::k16UC1, 1000, Bytes(std::vector<uint16_t>(12, 0))}),
              StatusIs(absl::StatusCode::kInvalidArgument, "no valid depth pixel"));
  EXPECT_THAT(DecodeDepthFrame({Kinect(), static_cast<DepthEncoding>(9), 1000, data}),
              StatusIs(absl::StatusCode::kInvalidArgument, "unknown depth encoding"));
}

TEST(BackProjectTest, PinholeAndZeroDistortionAgree) {
  std::vector<uint16_t> mm(12, 2000);
  const std::string data = Bytes(mm);
  CameraModel camera = Kinect();
  auto depth = DecodeDepthFrame({camera, DepthEncoding::k16UC1, 1000, data});
  ASSERT_THAT(depth, IsOk());
  const OrganizedCloud cloud = BackProject(*depth, camera);
  // Pixel (3, 2): x = (3 - 1.5) / 525 * 2, y = (2 - 1) / 525 * 2, z = 2.
  EXPECT_NEAR(cloud.At(3, 2).x(), 1.5 / 525 * 2, 1e-7);
  EXPECT_NEAR(cloud.At(3, 2).y(), 1.0 / 525 * 2, 1e-7);
  EXPECT_FLOAT_EQ(cloud.At(3, 2).z(), 2.0f);
  camera.distortion = {0, 0, 0, 0, 0};
  const OrganizedCloud same = BackProject(*depth, camera);
  EXPECT_NEAR(same.At(3, 2).x(), cloud.At(3, 2).x(), 1e-6);
  // Barrel distortion pulls an edge pixel's ray outwards once undistorted.
  camera.distortion = {-0.3, 0, 0, 0, 0};
  EXPECT_GT(std::abs(BackProject(*depth, camera).At(0, 0).x()), std::abs(cloud.At(0, 0).x()));
}

}  // namespace
}  // namespace afford
