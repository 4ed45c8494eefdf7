#include "core/point_alignment.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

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
  std::vector<Eigen::Vector3f> points = {{0, 0, 0}, {0.0005f, 0, 0}, {1e5f, 0, 0}, {1e5f, 0, 0.0005f}};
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
  for (Eigen::Vector3f& p : points) p = centres[blob(rng)] + Eigen::Vector3f(spread(rng), spread(rng), spread(rng));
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

// Points 5 mm apart on a patch 20 cm across with two bumps of different sizes: a surface
// that holds all six degrees of freedom, as an object's does.
std::vector<Eigen::Vector3f> BumpyPatch() {
  auto bump = [](float x, float y, float cx, float cy, float height, float width) {
    return height * std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (width * width));
  };
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) {
      const float x = -0.1f + 0.005f * i, y = -0.1f + 0.005f * j;
      points.emplace_back(x, y, bump(x, y, 0.03f, -0.02f, 0.03f, 0.03f) + bump(x, y, -0.04f, 0.03f, 0.02f, 0.02f));
    }
  }
  return points;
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
  EXPECT_GT(found, 100);   // both answers occur
  EXPECT_LT(found, 1900);
  // A point exactly at the limit is not within it, as for Nearest.
  const float at_sq = (points[0] - Eigen::Vector3f(points[0].x() + 0.5f, points[0].y(), points[0].z())).squaredNorm();
  EXPECT_FALSE(NearestPoints({points[0]}).AnyWithin(points[0] + Eigen::Vector3f(0.5f, 0, 0), at_sq));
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

// A motion that moves no point of the patch by more than 2 mm: less than half the spacing,
// so each point's nearest is its own counterpart and ICP finds the motion.
TEST(AlignIcpTest, RecoversAMotionSmallerThanThePointSpacing) {
  const std::vector<Eigen::Vector3f> surface = BumpyPatch();
  Eigen::Isometry3f motion = Eigen::Isometry3f::Identity();
  motion.linear() = Eigen::AngleAxisf(0.005f, Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized()).toRotationMatrix();
  motion.translation() = Eigen::Vector3f(0.001f, -0.0006f, 0.0004f);
  std::vector<Eigen::Vector3f> moved;
  for (const Eigen::Vector3f& p : surface) moved.push_back(motion * p);
  const NearestPoints target(moved);
  const IcpResult r = AlignIcp(surface, target, Eigen::Isometry3f::Identity(), {});
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.correspondences, static_cast<int>(surface.size()));
  EXPECT_LT((r.target_from_source.translation() - motion.translation()).norm(), 1e-5f);
  EXPECT_LT(Eigen::AngleAxisf(r.target_from_source.linear().transpose() * motion.linear()).angle(), 1e-4f);
}

TEST(AlignIcpTest, PlanarIcpTurnsOnlyAboutTheNormal) {
  const std::vector<Eigen::Vector3f> surface = BumpyPatch();
  const Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();
  Eigen::Isometry3f motion = Eigen::Isometry3f::Identity();
  motion.linear() = Eigen::AngleAxisf(0.01f, normal).toRotationMatrix();
  motion.translation() = Eigen::Vector3f(0.001f, 0.0007f, 0);
  std::vector<Eigen::Vector3f> moved;
  for (const Eigen::Vector3f& p : surface) moved.push_back(motion * p);
  const NearestPoints target(moved);
  IcpOptions options;
  options.plane_normal = normal;
  // Started 1 mm above: planar ICP does not move across the plane.
  Eigen::Isometry3f start = Eigen::Isometry3f::Identity();
  start.translation() = 0.001f * normal;
  const IcpResult r = AlignIcp(surface, target, start, options);
  ASSERT_TRUE(r.converged);
  EXPECT_NEAR(r.target_from_source.translation().z(), 0.001f, 1e-6f);
  EXPECT_NEAR((r.target_from_source.linear() * normal).dot(normal), 1.0f, 1e-6f);
  EXPECT_LT((r.target_from_source.translation().head<2>() - motion.translation().head<2>()).norm(), 1e-5f);
  EXPECT_NEAR(Eigen::AngleAxisf(r.target_from_source.linear()).angle(), 0.01f, 1e-4f);
}

// AlignIcp reuses a point's few nearest while it moves little; the correspondences, hence
// every step, must be those of asking for the nearest each time (here by brute force).
TEST(AlignIcpTest, StepsAreThoseOfAskingForTheNearestEveryTime) {
  const std::vector<Eigen::Vector3f> surface = BumpyPatch();
  std::vector<Eigen::Vector3f> source;
  for (size_t i = 0; i < surface.size(); i += 7) source.push_back(surface[i]);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> uniform(-1, 1);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::Isometry3f motion = Eigen::Isometry3f::Identity();
    motion.linear() = Eigen::AngleAxisf(0.1f * uniform(rng), Eigen::Vector3f(uniform(rng), uniform(rng), 1).normalized())
                          .toRotationMatrix();
    motion.translation() = 0.01f * Eigen::Vector3f(uniform(rng), uniform(rng), uniform(rng));
    std::vector<Eigen::Vector3f> moved;
    for (const Eigen::Vector3f& p : surface) moved.push_back(motion * p);
    const NearestPoints target(moved);
    IcpOptions options;  // 20 steps, 2 cm
    const IcpResult r = AlignIcp(source, target, Eigen::Isometry3f::Identity(), options);

    Eigen::Isometry3f reference = Eigen::Isometry3f::Identity();
    int steps = 0;
    const float max_sq = options.max_distance_m * options.max_distance_m;
    for (; steps < options.iterations;) {
      std::vector<Eigen::Vector3f> from, to;
      for (const Eigen::Vector3f& p : source) {
        const Eigen::Vector3f q = reference * p;
        int best = -1;
        float best_sq = max_sq;
        for (size_t j = 0; j < moved.size(); ++j) {
          const float sq = (moved[j] - q).squaredNorm();
          if (sq < best_sq) {
            best_sq = sq;
            best = static_cast<int>(j);
          }
        }
        if (best < 0) continue;
        from.push_back(q);
        to.push_back(moved[best]);
      }
      ++steps;
      Eigen::Isometry3f step = Eigen::Isometry3f::Identity();
      step.matrix() = Eigen::umeyama(Eigen::Map<const Eigen::Matrix3Xf>(from[0].data(), 3, from.size()),
                                     Eigen::Map<const Eigen::Matrix3Xf>(to[0].data(), 3, to.size()), false);
      reference = step * reference;
      if ((step.matrix() - Eigen::Matrix4f::Identity()).squaredNorm() < options.epsilon) break;
    }
    ASSERT_TRUE(r.converged);
    EXPECT_EQ(r.iterations, steps) << "trial " << trial;
    EXPECT_LT((r.target_from_source.matrix() - reference.matrix()).cwiseAbs().maxCoeff(), 1e-5f) << "trial " << trial;
  }
}

TEST(AlignIcpTest, TooFewCorrespondencesIsNotConverged) {
  const NearestPoints target(std::vector<Eigen::Vector3f>{{0, 0, 0}, {0.01f, 0, 0}});
  const IcpResult r = AlignIcp({{1, 1, 1}, {1, 1.01f, 1}, {1.01f, 1, 1}}, target, Eigen::Isometry3f::Identity(), {});
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.correspondences, 0);
}

}  // namespace
}  // namespace afford
