#include "core/geometry/nearest_points.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace afford {
namespace {

// NeighboursWithin against the k-d tree's radius query: the same points, in index order.
void ExpectSameAsRadiusQueries(const std::vector<Eigen::Vector3f>& points, float radius) {
  const NearestPoints index(points);
  const NeighbourLists lists = NeighboursWithin(points, radius * radius);
  ASSERT_EQ(lists.size(), points.size());
  std::vector<int> around;
  for (size_t i = 0; i < points.size(); ++i) {
    index.WithinRadius(points[i], radius * radius, around);
    std::sort(around.begin(), around.end());
    EXPECT_EQ(std::vector<int>(lists.begin(i), lists.end(i)), around) << "point " << i;
  }
}

TEST(NeighboursWithinTest, HoldsWhatRadiusQueriesFind) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> uniform(-0.1f, 0.1f);
  std::vector<Eigen::Vector3f> points(800);
  for (Eigen::Vector3f& p : points) p = {uniform(rng), uniform(rng), 0.5f + uniform(rng)};
  ExpectSameAsRadiusQueries(points, 0.02f);
  // Points on a grid of the radius's spacing: pairs right at the radius are not neighbours.
  std::vector<Eigen::Vector3f> grid;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) grid.emplace_back(-0.015f * i, 0.015f * j, 1.0f);
  }
  ExpectSameAsRadiusQueries(grid, 0.015f);
  const NeighbourLists lists = NeighboursWithin(grid, 0.015f * 0.015f);
  EXPECT_EQ(lists.count(0), 1u);  // only itself
  EXPECT_EQ(NeighboursWithin(grid, 0.0151f * 0.0151f).count(0), 3u);
}

TEST(NeighboursWithinTest, PointsSpreadFarBeyondTheCellsAndEmptyInput) {
  // Two groups 100 km apart with a radius of 1 mm: the cells are made larger, not wrapped.
  std::vector<Eigen::Vector3f> points = {
      {0, 0, 0}, {0.0005f, 0, 0}, {1e5f, 0, 0}, {1e5f, 0, 0.0005f}};
  const NeighbourLists lists = NeighboursWithin(points, 0.001f * 0.001f);
  EXPECT_EQ(std::vector<int>(lists.begin(0), lists.end(0)), (std::vector<int>{0, 1}));
  EXPECT_EQ(std::vector<int>(lists.begin(3), lists.end(3)), (std::vector<int>{2, 3}));
  EXPECT_EQ(NeighboursWithin({}, 1.0f).size(), 0u);
}

TEST(ClusterByDistanceTest, ClustersAreTheConnectedGroupsNumberedByFirstPoint) {
  // Random points in three blobs and between them: against a brute-force flood fill.
  std::mt19937 rng(9);
  std::normal_distribution<float> spread(0.0f, 0.02f);
  std::uniform_int_distribution<int> blob(0, 2);
  const Eigen::Vector3f centres[3] = {{0, 0, 1}, {0.3f, 0, 1}, {0, 0.3f, 1.2f}};
  std::vector<Eigen::Vector3f> points(600);
  for (Eigen::Vector3f& p : points)
    p = centres[blob(rng)] + Eigen::Vector3f(spread(rng), spread(rng), spread(rng));
  const float tolerance = 0.012f;
  std::vector<int> expected(points.size(), -1);
  int clusters = 0;
  for (size_t seed = 0; seed < points.size(); ++seed) {
    if (expected[seed] >= 0) continue;
    std::vector<size_t> frontier = {seed};
    expected[seed] = clusters;
    while (!frontier.empty()) {
      const size_t p = frontier.back();
      frontier.pop_back();
      for (size_t q = 0; q < points.size(); ++q) {
        if (expected[q] < 0 && (points[q] - points[p]).squaredNorm() < tolerance * tolerance) {
          expected[q] = clusters;
          frontier.push_back(q);
        }
      }
    }
    ++clusters;
  }
  EXPECT_EQ(ClusterByDistance(points, tolerance), expected);
  EXPECT_GT(clusters, 3);  // the outliers make clusters of their own
  EXPECT_LT(clusters, 300);
}

// `n` points drawn uniformly in a 20 cm cube about the origin.
std::vector<Eigen::Vector3f> InCube(size_t n, std::mt19937& rng) {
  std::uniform_real_distribution<float> uniform(-0.1f, 0.1f);
  std::vector<Eigen::Vector3f> points(n);
  for (Eigen::Vector3f& p : points) p = {uniform(rng), uniform(rng), uniform(rng)};
  return points;
}

TEST(NearestPointsTest, AnyWithinSaysWhetherNearestFindsOne) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> uniform(-0.1f, 0.1f);
  const std::vector<Eigen::Vector3f> points = InCube(400, rng);
  const NearestPoints index(points);
  int found = 0;
  for (int q = 0; q < 2000; ++q) {
    const Eigen::Vector3f query(uniform(rng), uniform(rng), uniform(rng));
    const float max_sq = 0.012f * 0.012f;
    const bool any = index.AnyWithin(query, max_sq);
    ASSERT_EQ(any, index.Nearest(query, max_sq, nullptr) >= 0) << q;
    found += any;
  }
  EXPECT_GT(found, 100);  // both answers occur
  EXPECT_LT(found, 1900);
  // A point exactly at the limit is not within it, as for Nearest.
  const float at_sq =
      (points[0] - Eigen::Vector3f(points[0].x() + 0.5f, points[0].y(), points[0].z()))
          .squaredNorm();
  EXPECT_FALSE(
      NearestPoints({points[0]}).AnyWithin(points[0] + Eigen::Vector3f(0.5f, 0, 0), at_sq));
  EXPECT_FALSE(NearestPoints({}).AnyWithin(points[0], 1.0f));
}

TEST(NearestPointsTest, NearestFewAreTheClosestInOrderAndBoundTheRest) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> uniform(-0.1f, 0.1f);
  const std::vector<Eigen::Vector3f> points = InCube(500, rng);
  const NearestPoints index(points);
  const float max_sq = 0.03f * 0.03f;
  int found_all = 0, found_some = 0;
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3f query(uniform(rng), uniform(rng), uniform(rng));
    std::vector<std::pair<float, int>> all;
    for (size_t i = 0; i < points.size(); ++i) {
      const float sq = (points[i] - query).squaredNorm();
      if (sq < max_sq) all.emplace_back(sq, static_cast<int>(i));
    }
    std::sort(all.begin(), all.end());
    int indices[NearestPoints::kFew];
    float sqs[NearestPoints::kFew], beyond_sq = 0;
    const int count = index.NearestFew(query, max_sq, indices, sqs, &beyond_sq);
    ASSERT_EQ(count, std::min<int>(NearestPoints::kFew, static_cast<int>(all.size())));
    for (int f = 0; f < count; ++f) {
      EXPECT_EQ(indices[f], all[f].second);
      EXPECT_FLOAT_EQ(sqs[f], all[f].first);
    }
    // Every point not returned is at least beyond_sq away.
    if (count == NearestPoints::kFew) {
      EXPECT_FLOAT_EQ(beyond_sq, all[count - 1].first);
      ++found_all;
    } else {
      EXPECT_EQ(beyond_sq, max_sq);
      found_some += count > 0;
    }
  }
  // The queries cover both cases.
  EXPECT_GT(found_all, 50);
  EXPECT_GT(found_some, 10);
}

}  // namespace
}  // namespace afford
