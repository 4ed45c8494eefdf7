#include "core/affordance/observed_shape.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace afford {
namespace {

// Points of shapes on a support z = 0 (normal +z, towards a camera above), as a camera above
// and to the side (-y) sees them, every 2.5 mm.
constexpr float kStep = 0.0025f;

std::vector<Eigen::Vector3f> OpenCup(float radius, float height, float wall) {
  std::vector<Eigen::Vector3f> p;
  for (float x = -radius; x <= radius; x += kStep) {
    for (float y = -radius; y <= radius; y += kStep) {
      const float r = std::hypot(x, y);
      if (r < radius - wall)
        p.emplace_back(x, y, 0.01f);  // the inside bottom
      else if (r <= radius)
        p.emplace_back(x, y, height);  // the rim
    }
  }
  for (float a = -M_PI; a < 0; a += kStep / radius) {  // the outer wall facing the camera
    for (float z = 0; z < height; z += kStep) {
      p.emplace_back(radius * std::cos(a), radius * std::sin(a), z);
    }
  }
  return p;
}

std::vector<Eigen::Vector3f> ClosedBox(float length, float width, float height) {
  std::vector<Eigen::Vector3f> p;
  for (float x = -length / 2; x <= length / 2; x += kStep) {
    for (float y = -width / 2; y <= width / 2; y += kStep) p.emplace_back(x, y, height);
    for (float z = 0; z < height; z += kStep) p.emplace_back(x, -width / 2, z);  // front side
  }
  return p;
}

// Axis along x, resting on the support: the surface y = r sin t, z = r + r cos t, of which a
// camera above and to the side (-y, +z) sees t in (-3/4 pi, pi/4).
std::vector<Eigen::Vector3f> LyingCylinder(float radius, float length) {
  std::vector<Eigen::Vector3f> p;
  for (float x = -length / 2; x <= length / 2; x += kStep) {
    for (float t = -0.75f * M_PI; t < 0.25f * M_PI; t += kStep / radius) {
      p.emplace_back(x, radius * std::sin(t), radius + radius * std::cos(t));
    }
  }
  return p;
}

const Eigen::Vector3f kUp = Eigen::Vector3f::UnitZ();

TEST(ObservedShapeTest, AnOpenCupSeenFromAboveHasABasinBelowItsRim) {
  const ObservedShape cup = MeasureObservedShape(OpenCup(0.04f, 0.10f, 0.004f), kUp, 0);
  EXPECT_NEAR(cup.height_m, 0.10, 0.003);
  // Extents are robust (the 1st to 99th percentile), so a disc measures a little short.
  EXPECT_NEAR(cup.length_m, 0.08, 0.01);
  EXPECT_NEAR(cup.width_m, 0.08, 0.01);
  EXPECT_GT(cup.basin_share, 0.5);
  EXPECT_NEAR(cup.basin_depth_m, 0.09, 0.01);
  EXPECT_LT(cup.outline_roundness, 0.05);
  EXPECT_NEAR(cup.tipping_rad, std::atan2(0.04, 0.05), 0.05);
}

TEST(ObservedShapeTest, AClosedBoxHasALevelTopAndNoBasin) {
  const ObservedShape box = MeasureObservedShape(ClosedBox(0.20f, 0.10f, 0.05f), kUp, 0);
  EXPECT_NEAR(box.height_m, 0.05, 0.003);
  EXPECT_NEAR(box.length_m, 0.20, 0.01);
  EXPECT_NEAR(box.width_m, 0.10, 0.01);
  EXPECT_EQ(box.basin_share, 0);
  EXPECT_GT(box.top_level_share, 0.9);
  EXPECT_NEAR(box.top_area_m2, 0.02, 0.004);
  EXPECT_GT(box.outline_roundness,
            MeasureObservedShape(OpenCup(0.04f, 0.10f, 0.004f), kUp, 0).outline_roundness);
}

TEST(ObservedShapeTest, ALyingCylinderIsRoundAcrossItsLongAxisAndTouchesTheSupport) {
  const ObservedShape lying = MeasureObservedShape(LyingCylinder(0.05f, 0.30f), kUp, 0);
  EXPECT_NEAR(lying.height_m, 0.10, 0.004);
  EXPECT_NEAR(lying.length_m, 0.30, 0.01);
  EXPECT_LT(lying.lying_roundness, 0.03);
  EXPECT_LT(lying.lying_tangency, 0.05);
  EXPECT_NEAR(lying.lying_radius_ratio, 1.0, 0.05);
  const ObservedShape box = MeasureObservedShape(ClosedBox(0.30f, 0.10f, 0.10f), kUp, 0);
  EXPECT_GT(box.lying_roundness, 3 * lying.lying_roundness);
}

// A chair seen from above: a 0.4 m square seat at 0.45 m and a back rising to 0.9 m behind it.
TEST(ObservedShapeTest, AChairsSeatIsFoundBelowItsBack) {
  std::vector<Eigen::Vector3f> chair;
  for (float x = -0.2f; x <= 0.2f; x += kStep) {
    for (float y = -0.2f; y <= 0.15f; y += kStep) chair.emplace_back(x, y, 0.45f);
    for (float y = 0.15f; y <= 0.2f; y += kStep) chair.emplace_back(x, y, 0.9f);
    for (float z = 0; z < 0.45f; z += kStep) chair.emplace_back(x, -0.2f, z);  // the front
  }
  const ObservedShape seen = MeasureObservedShape(chair, kUp, 0);
  EXPECT_NEAR(seen.height_m, 0.9, 0.01);
  EXPECT_NEAR(seen.seat_area_m2, 0.4 * 0.35, 0.02);
  // A table top at 0.75 m is no seat.
  EXPECT_EQ(MeasureObservedShape(ClosedBox(0.8f, 0.6f, 0.75f), kUp, 0).seat_area_m2, 0);
}

TEST(ObservedShapeTest, TheSupportFrameComesFromThePlaneNotTheCamera) {
  // The same cup seen in a camera frame turned and moved: the same measures.
  const Eigen::Matrix3f turn =
      (Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 0.5f).normalized())).toRotationMatrix();
  const Eigen::Vector3f shift(0.1f, -0.2f, 0.9f);
  std::vector<Eigen::Vector3f> moved;
  for (const Eigen::Vector3f& p : OpenCup(0.04f, 0.10f, 0.004f)) moved.push_back(turn * p + shift);
  const Eigen::Vector3f normal = turn * kUp;
  const float offset = -normal.dot(shift);
  const ObservedShape a = MeasureObservedShape(OpenCup(0.04f, 0.10f, 0.004f), kUp, 0);
  const ObservedShape b = MeasureObservedShape(moved, normal, offset);
  EXPECT_NEAR(a.height_m, b.height_m, 1e-4);
  EXPECT_NEAR(a.basin_depth_m, b.basin_depth_m, 0.005);
  EXPECT_NEAR(a.basin_share, b.basin_share, 0.1);
}

TEST(ObservedShapeTest, TooFewPointsMeasureNothingAndPredictNothing) {
  const ObservedShape few = MeasureObservedShape({{0, 0, 0.1f}, {0.01f, 0, 0.1f}}, kUp, 0);
  EXPECT_EQ(few.points, 2);
  EXPECT_EQ(few.height_m, 0);
  ShapeAffordanceModel model;
  model.scale.fill(1);
  model.affordance[0].trained = true;
  const auto p = PredictShapeAffordances(model, few);
  for (double v : p) EXPECT_EQ(v, -1);
}

// Two kinds of shape, an affordance there for 90% of the cups and 40% of the boxes: the
// fitted probabilities follow those shares (calibrated); a class-balanced fit reweighs them as
// if both classes were equally common.
TEST(ShapeAffordanceModelTest, ProbabilitiesFollowHowOftenAnAffordanceIsThere) {
  std::vector<ShapeSample> samples;
  const ObservedShape cup = MeasureObservedShape(OpenCup(0.04f, 0.10f, 0.004f), kUp, 0);
  const ObservedShape box = MeasureObservedShape(ClosedBox(0.20f, 0.10f, 0.05f), kUp, 0);
  for (int i = 0; i < 100; ++i) {
    ShapeSample s;
    s.shape = i < 50 ? cup : box;
    s.available.fill(-1);
    s.available[1] = i < 50 ? (i < 45) : (i < 70);  // cups 45 of 50, boxes 20 of 50
    samples.push_back(s);
  }
  const ShapeAffordanceModel model = FitShapeAffordanceModel(samples, 1e-3);
  EXPECT_TRUE(model.affordance[1].trained);
  EXPECT_FALSE(model.affordance[0].trained);  // no labels: no answer
  EXPECT_NEAR(PredictShapeAffordances(model, cup)[1], 0.9, 0.01);
  EXPECT_NEAR(PredictShapeAffordances(model, box)[1], 0.4, 0.01);
  EXPECT_EQ(PredictShapeAffordances(model, cup)[0], -1);
  // Balanced: 65 positives and 35 negatives weigh half each, so a box's 20 : 30 becomes
  // 20 / 65 : 30 / 35.
  const ShapeAffordanceModel balanced = FitShapeAffordanceModel(samples, 1e-3, true);
  const double expected = (20.0 / 65) / (20.0 / 65 + 30.0 / 35);
  EXPECT_NEAR(PredictShapeAffordances(balanced, box)[1], expected, 0.01);
}

}  // namespace
}  // namespace afford
