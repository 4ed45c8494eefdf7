// A cluster cut at its concave creases: where two surfaces meet folded away from the camera
// (a valley, as where a bottle stands before a box) it falls apart; where they meet folded
// towards it (a ridge, a box's edge) or bend smoothly (a ball) it stays whole.

#include "core/recognition/convex_parts.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

namespace afford {
namespace {

using recognition_internal::ConvexParts;
using recognition_internal::ConvexPartsOptions;
using recognition_internal::JoinSmallSegments;
using Segments = std::vector<std::vector<uint32_t>>;

constexpr int kWidth = 640, kHeight = 480;
constexpr float kFocal = 525, kCx = 319.5f, kCy = 239.5f;

// A Kinect-like camera's cloud of the surface `depth_along` gives for each pixel's ray (the
// distance along z, none where the surface is not), over the image's central 240 x 240 pixels;
// `pixels` gets those pixels.
OrganizedCloud RayCast(const std::function<float(float, float)>& depth_along,
                       std::vector<int>& pixels) {
  OrganizedCloud cloud;
  cloud.width_px = kWidth;
  cloud.height_px = kHeight;
  cloud.points.assign(kWidth * kHeight, Eigen::Vector3f::Zero());
  for (int y = kHeight / 2 - 120; y < kHeight / 2 + 120; ++y) {
    for (int x = kWidth / 2 - 120; x < kWidth / 2 + 120; ++x) {
      const float dx = (x - kCx) / kFocal, dy = (y - kCy) / kFocal;
      const float z = depth_along(dx, dy);
      if (!(z > 0)) continue;
      cloud.points[y * kWidth + x] = Eigen::Vector3f(dx * z, dy * z, z);
      pixels.push_back(y * kWidth + x);
    }
  }
  return cloud;
}

TEST(ConvexPartsTest, AValleyFallsApartAtItsCrease) {
  // z = 1 - 0.6 |x|: two planes folded away from the camera, meeting 62 degrees from flat.
  std::vector<int> pixels;
  const OrganizedCloud cloud =
      RayCast([](float dx, float) { return 1 / (1 + 0.6f * std::abs(dx)); }, pixels);
  const auto parts = ConvexParts(cloud, pixels, ConvexPartsOptions{});
  ASSERT_GE(parts.size(), 2u);
  // The two largest parts are the two sides, each nearly whole and reaching over the crease
  // by a supervoxel at most; what is left is the strip of supervoxels astride it.
  size_t rest = pixels.size();
  for (size_t i = 0; i < 2; ++i) {
    int left = 0;
    for (const int pixel : parts[i]) left += cloud.points[pixel].x() < 0 ? 1 : 0;
    const size_t other_side = std::min<size_t>(left, parts[i].size() - left);
    EXPECT_LT(other_side, parts[i].size() / 100) << left << " of " << parts[i].size();
    EXPECT_GT(parts[i].size(), pixels.size() * 9 / 20);
    rest -= parts[i].size();
  }
  EXPECT_LT(rest, pixels.size() / 20);
}

TEST(ConvexPartsTest, ARidgeAndABallStayWhole) {
  std::vector<int> ridge_pixels;
  const OrganizedCloud ridge =
      RayCast([](float dx, float) { return 1 / (1 - 0.6f * std::abs(dx)); }, ridge_pixels);
  EXPECT_EQ(ConvexParts(ridge, ridge_pixels, ConvexPartsOptions{}).size(), 1u);
  // A ball 0.3 m across, 1 m away: the ray's first hit of the sphere.
  std::vector<int> ball_pixels;
  const OrganizedCloud ball = RayCast(
      [](float dx, float dy) {
        const Eigen::Vector3f d = Eigen::Vector3f(dx, dy, 1).normalized(), c(0, 0, 1);
        const float along = d.dot(c), miss = (c - along * d).squaredNorm();
        const float r = 0.15f;
        if (miss > r * r) return -1.0f;
        return (along - std::sqrt(r * r - miss)) * d.z();
      },
      ball_pixels);
  EXPECT_EQ(ConvexParts(ball, ball_pixels, ConvexPartsOptions{}).size(), 1u);
}

TEST(ConvexPartsTest, PartsBelowTheirMinimumAreLeftOut) {
  std::vector<int> pixels;
  const OrganizedCloud cloud =
      RayCast([](float dx, float) { return 1 / (1 + 0.6f * std::abs(dx)); }, pixels);
  ConvexPartsOptions options;
  options.min_pixels = static_cast<int>(pixels.size());  // more than either side has
  EXPECT_TRUE(ConvexParts(cloud, pixels, options).empty());
}

TEST(ConvexPartsTest, ASmallSegmentJoinsItsLargestNeighbour) {
  // A strip of one supervoxel (6) between two sides of five, and a segment of two (12, 13)
  // touching only the right side; a lone small segment (20) touches nothing.
  const Segments segments = {{1, 2, 3, 4, 5}, {6}, {7, 8, 9, 10, 11, 14}, {12, 13}, {20}};
  const std::multimap<uint32_t, uint32_t> adjacency = {{1, 2}, {2, 3},   {5, 6},   {6, 7},
                                                       {7, 8}, {11, 12}, {12, 13}, {13, 14}};
  const Segments joined = JoinSmallSegments(segments, adjacency, 3);
  EXPECT_EQ(joined, (Segments{{1, 2, 3, 4, 5}, {6, 7, 8, 9, 10, 11, 12, 13, 14}, {20}}));
  // Nothing is small enough below one supervoxel.
  EXPECT_EQ(JoinSmallSegments(segments, adjacency, 0),
            (Segments{{1, 2, 3, 4, 5}, {6}, {7, 8, 9, 10, 11, 14}, {12, 13}, {20}}));
}

TEST(ConvexPartsTest, JoiningDependsNotOnTheOrderSegmentsComeIn) {
  // The strip 6 touches two sides of five: a tie, which goes to the side of the lowest label,
  // however the segments, their labels and the adjacency pairs are ordered.
  const std::multimap<uint32_t, uint32_t> adjacency = {{5, 6}, {6, 7}};
  const Segments expected = {{1, 2, 3, 4, 5, 6}, {7, 8, 9, 10, 11}};
  EXPECT_EQ(JoinSmallSegments({{1, 2, 3, 4, 5}, {6}, {7, 8, 9, 10, 11}}, adjacency, 3), expected);
  EXPECT_EQ(JoinSmallSegments({{11, 10, 9, 8, 7}, {6}, {5, 4, 3, 2, 1}}, adjacency, 3), expected);
  EXPECT_EQ(JoinSmallSegments({{6}, {7, 8, 9, 10, 11}, {3, 1, 2, 5, 4}}, {{6, 5}, {7, 6}}, 3),
            expected);
}

}  // namespace
}  // namespace afford
