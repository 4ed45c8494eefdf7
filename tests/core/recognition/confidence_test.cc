#include "core/recognition/confidence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/recognition/frame_recognition.h"
#include "core/recognition/verification.h"

namespace afford {
namespace {

ConfidenceFeatures Typical() {
  ConfidenceFeatures f;
  f.model_support = 0.95;
  f.cluster_explained = 0.9;
  f.score_margin = 0.2;
  f.rmse_to_noise = 0.3;
  f.extents_mismatch = 0.1;
  return f;
}

TEST(ConfidenceTest, StaysInsideZeroAndOneForAnyEvidence) {
  const ConfidenceModel& model = DefaultConfidenceModel();
  for (double v : {-1e9, -5.0, 0.0, 0.5, 1.0, 7.0, 1e9}) {
    ConfidenceFeatures f = Typical();
    f.model_support = v;
    f.extents_mismatch = -v;
    const double c = Confidence(model, f);
    EXPECT_GE(c, 0.0);
    EXPECT_LE(c, 1.0);
  }
  ConfidenceFeatures nan = Typical();
  nan.rmse_to_noise = std::nan("");
  EXPECT_TRUE(std::isfinite(Confidence(model, nan)));
}

// More support, more explained, a wider margin: never less confident; a larger residual or
// size mismatch: never more.
TEST(ConfidenceTest, IsMonotoneInEachFeatureTheWayItsSignSays) {
  const ConfidenceModel& model = DefaultConfidenceModel();
  double ConfidenceFeatures::*fields[] = {
      &ConfidenceFeatures::model_support, &ConfidenceFeatures::cluster_explained,
      &ConfidenceFeatures::score_margin, &ConfidenceFeatures::rmse_to_noise,
      &ConfidenceFeatures::extents_mismatch};
  for (int i = 0; i < kConfidenceTerms; ++i) {
    double previous = -1;
    for (double v = 0; v <= 2.0; v += 0.05) {
      ConfidenceFeatures f = Typical();
      f.*fields[i] = ConfidenceModel::kSigns[i] > 0 ? v : 2.0 - v;
      const double c = Confidence(model, f);
      EXPECT_GE(c, previous) << "feature " << i << " at " << v;
      previous = c;
    }
  }
}

TEST(ConfidenceTest, AWeightOfTheWrongSignIsReadAsZero) {
  ConfidenceModel model;
  model.weights[3] = +2;  // rmse_to_noise may not raise the confidence
  ConfidenceFeatures f;
  f.rmse_to_noise = 10;
  EXPECT_DOUBLE_EQ(Confidence(model, f), 0.5);
}

// Samples drawn from a known logistic model: the fit recovers its weights, and its
// probabilities are calibrated on fresh samples of the same model.
TEST(ConfidenceTest, FitRecoversALogisticModelAndIsCalibrated) {
  ConfidenceModel truth;
  truth.bias = -6;
  truth.weights = {4, 3, 2, -1, -2};
  auto draw = [&](uint64_t seed, int n) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<ConfidenceSample> samples;
    for (int i = 0; i < n; ++i) {
      ConfidenceSample s;
      s.features = {0.5 + 0.5 * u(rng), 0.4 + 0.6 * u(rng), u(rng), 2 * u(rng), u(rng)};
      s.right = u(rng) < Confidence(truth, s.features);
      samples.push_back(s);
    }
    return samples;
  };
  const ConfidenceModel fitted = FitConfidenceModel(draw(1, 20000), 1e-6);
  EXPECT_NEAR(fitted.bias, truth.bias, 0.6);
  for (int i = 0; i < kConfidenceTerms; ++i) EXPECT_NEAR(fitted.weights[i], truth.weights[i], 0.5);
  std::vector<double> confidences;
  std::vector<bool> right;
  for (const ConfidenceSample& s : draw(2, 20000)) {
    confidences.push_back(Confidence(fitted, s.features));
    right.push_back(s.right);
  }
  EXPECT_LT(MeasureCalibration(confidences, right).expected_error, 0.02);
}

TEST(ConfidenceTest, FitKeepsWeightsOnTheirSide) {
  // Evidence where a large residual goes with right answers: the fit may not learn that.
  std::vector<ConfidenceSample> samples;
  for (int i = 0; i < 200; ++i) {
    ConfidenceSample s;
    s.features.rmse_to_noise = i % 2 ? 2.0 : 0.1;
    s.right = i % 2 == 1;
    samples.push_back(s);
  }
  const ConfidenceModel fitted = FitConfidenceModel(samples);
  EXPECT_EQ(fitted.weights[3], 0.0);
  EXPECT_NEAR(Confidence(fitted, samples[0].features), 0.5, 1e-6);
  EXPECT_EQ(FitConfidenceModel({}).bias, 0.0);
}

TEST(ConfidenceTest, CalibrationBinsCountAndMeasureTheGap) {
  // Four answers at 0.9, three right; four at 0.15, one right.
  const std::vector<double> c = {0.9, 0.9, 0.9, 0.9, 0.15, 0.15, 0.15, 0.15};
  const std::vector<bool> r = {true, true, true, false, true, false, false, false};
  const Calibration calibration = MeasureCalibration(c, r, 10);
  ASSERT_EQ(calibration.bins.size(), 10u);
  EXPECT_EQ(calibration.bins[9].count, 4);
  EXPECT_EQ(calibration.bins[1].count, 4);
  EXPECT_DOUBLE_EQ(calibration.bins[9].share_right, 0.75);
  EXPECT_DOUBLE_EQ(calibration.bins[1].share_right, 0.25);
  EXPECT_NEAR(calibration.expected_error, 0.5 * 0.15 + 0.5 * 0.10, 1e-12);
}

std::vector<Eigen::Vector3f> BoxPoints(float x, float y, float z) {
  std::vector<Eigen::Vector3f> out;
  for (float a = 0; a <= 1.0001f; a += 0.05f) {
    for (float b = 0; b <= 1.0001f; b += 0.05f) {
      out.emplace_back(a * x, b * y, 0);
      out.emplace_back(a * x, b * y, z);
      out.emplace_back(a * x, 0, b * z);
      out.emplace_back(0, a * y, b * z);
    }
  }
  return out;
}

// The residual is read against what a right pose leaves: the depth noise at the object's
// distance (growing with its square) and the model's sampling together. A fit leaving exactly
// that reads 1 near the camera, where the sampling dominates, as far away, where the noise does.
TEST(ConfidenceFeaturesTest, TheResidualIsReadAgainstNoiseAndSamplingTogether) {
  constexpr double kNoiseAt1m = 0.003, kSampling = 0.002;
  for (const double distance : {0.4, 1.0, 2.5}) {
    ObjectHypothesis h;
    h.camera_from_object.translation() = Eigen::Vector3d(0, 0, distance);
    h.sampling_rmse_m = kSampling;
    const double noise = kNoiseAt1m * distance * distance;
    h.rmse_m = std::sqrt(noise * noise + kSampling * kSampling);
    EXPECT_NEAR(ConfidenceFeaturesOf(h, kNoiseAt1m).rmse_to_noise, 1.0, 1e-12) << distance;
    h.rmse_m *= 2;
    EXPECT_NEAR(ConfidenceFeaturesOf(h, kNoiseAt1m).rmse_to_noise, 2.0, 1e-12) << distance;
  }
  // A rendered frame (no noise measured) still has the sampling and a 1 mm noise floor.
  ObjectHypothesis clean;
  clean.camera_from_object.translation() = Eigen::Vector3d(0, 0, 1);
  clean.sampling_rmse_m = kSampling;
  clean.rmse_m = std::hypot(0.001, kSampling);
  EXPECT_NEAR(ConfidenceFeaturesOf(clean, 0).rmse_to_noise, 1.0, 1e-12);
}

TEST(ExtentsMismatchTest, ZeroForTheSameSizeAndTheLogRatioOfTheWorstAxis) {
  const Eigen::Vector3f up = Eigen::Vector3f::UnitZ();
  const auto soup_can = BoxPoints(0.066f, 0.066f, 0.102f);
  EXPECT_NEAR(ExtentsMismatch(soup_can, soup_can, up), 0.0, 1e-9);
  // A potted-meat can is 8.4 cm tall and 10 x 5.7 cm across: its worst axis is 10 vs 6.6 cm
  // (the 2nd-98th percentile spans of the sampled sides).
  const auto potted_meat = BoxPoints(0.100f, 0.057f, 0.084f);
  const double mismatch = ExtentsMismatch(potted_meat, soup_can, up);
  EXPECT_GT(mismatch, std::log((0.09 + 0.01) / (0.066 + 0.01)));
  EXPECT_LT(mismatch, std::log((0.10 + 0.01) / (0.06 + 0.01)));
  EXPECT_DOUBLE_EQ(ExtentsMismatch({}, soup_can, up), 3.0);
}

}  // namespace
}  // namespace afford
