#include "core/recognition/icp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace afford {
namespace {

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
      points.emplace_back(
          x, y, bump(x, y, 0.03f, -0.02f, 0.03f, 0.03f) + bump(x, y, -0.04f, 0.03f, 0.02f, 0.02f));
    }
  }
  return points;
}

// A motion that moves no point of the patch by more than 2 mm: less than half the spacing,
// so each point's nearest is its own counterpart and ICP finds the motion.
TEST(AlignIcpTest, RecoversAMotionSmallerThanThePointSpacing) {
  const std::vector<Eigen::Vector3f> surface = BumpyPatch();
  Eigen::Isometry3f motion = Eigen::Isometry3f::Identity();
  motion.linear() =
      Eigen::AngleAxisf(0.005f, Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized()).toRotationMatrix();
  motion.translation() = Eigen::Vector3f(0.001f, -0.0006f, 0.0004f);
  std::vector<Eigen::Vector3f> moved;
  for (const Eigen::Vector3f& p : surface) moved.push_back(motion * p);
  const NearestPoints target(moved);
  const IcpResult r = AlignIcp(surface, target, Eigen::Isometry3f::Identity(), {});
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.correspondences, static_cast<int>(surface.size()));
  EXPECT_LT((r.target_from_source.translation() - motion.translation()).norm(), 1e-5f);
  EXPECT_LT(Eigen::AngleAxisf(r.target_from_source.linear().transpose() * motion.linear()).angle(),
            1e-4f);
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
  EXPECT_LT((r.target_from_source.translation().head<2>() - motion.translation().head<2>()).norm(),
            1e-5f);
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
    motion.linear() = Eigen::AngleAxisf(0.1f * uniform(rng),
                                        Eigen::Vector3f(uniform(rng), uniform(rng), 1).normalized())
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
      step.matrix() =
          Eigen::umeyama(Eigen::Map<const Eigen::Matrix3Xf>(from[0].data(), 3, from.size()),
                         Eigen::Map<const Eigen::Matrix3Xf>(to[0].data(), 3, to.size()), false);
      reference = step * reference;
      if ((step.matrix() - Eigen::Matrix4f::Identity()).squaredNorm() < options.epsilon) break;
    }
    ASSERT_TRUE(r.converged);
    EXPECT_EQ(r.iterations, steps) << "trial " << trial;
    EXPECT_LT((r.target_from_source.matrix() - reference.matrix()).cwiseAbs().maxCoeff(), 1e-5f)
        << "trial " << trial;
  }
}

TEST(AlignIcpTest, TooFewCorrespondencesIsNotConverged) {
  const NearestPoints target(std::vector<Eigen::Vector3f>{{0, 0, 0}, {0.01f, 0, 0}});
  const IcpResult r = AlignIcp({{1, 1, 1}, {1, 1.01f, 1}, {1.01f, 1, 1}}, target,
                               Eigen::Isometry3f::Identity(), {});
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.correspondences, 0);
}

}  // namespace
}  // namespace afford
