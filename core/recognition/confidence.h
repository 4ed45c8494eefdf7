#pragma once
// How likely a recognised object is right: its model and the stable pose it rests in. A
// logistic model on the evidence verification measures, each weight held to the sign physics
// gives it (more of the model confirmed or of the cluster explained, a wider margin over the
// next model: more likely right; a larger fit residual relative to the sensor's noise, or
// measured extents further from the model's: less), fitted on synthetic scenes with unknown
// distractors by bench/confidence_eval and checked on scenes of other categories
// (docs/confidence.md).

#include <array>
#include <vector>

namespace afford {

// The evidence of one answer, each term dimensionless.
struct ConfidenceFeatures {
  double model_support = 0;      // share of the model's visible surface the frame confirms
  double cluster_explained = 0;  // share of the cluster's points the model explains
  double score_margin = 0;       // its score less the best other model's on the same points
  double rmse_to_noise = 0;      // fit residual over the sensor's depth noise at that distance
  double extents_mismatch = 0;   // max over the box axes of |log(cluster extent / model's)|
};

inline constexpr int kConfidenceTerms = 5;
inline constexpr double kShareFloor = 0.02;

// The features as the model's inputs, in ConfidenceFeatures order: the two shares as
// -log(kShareFloor + 1 - share) (each increasing in its share), the others as they are.
std::array<double, kConfidenceTerms> ConfidenceInputs(const ConfidenceFeatures& f);

struct ConfidenceModel {
  double bias = 0;
  std::array<double, kConfidenceTerms> weights{};
  // Per input: +1 the weight may not be negative, -1 not positive.
  static constexpr std::array<int, kConfidenceTerms> kSigns = {+1, +1, +1, -1, -1};
};

// The model the service answers with: how likely an answer that passed all of the service's
// checks, its size among them, is right (fitted as docs/confidence.md describes).
const ConfidenceModel& DefaultConfidenceModel();

// The model recognition's own choices read (whether a cluster is cut, whether a stack stands,
// which of a cluster's explanations wins): how likely a hypothesis is right before its size is
// checked, which comes after those choices. Kept apart so that refitting what the service
// answers does not move what it finds.
const ConfidenceModel& DecisionConfidenceModel();

// The probability, in (0, 1); monotone in each feature in the direction of its sign.
double Confidence(const ConfidenceModel& model, const ConfidenceFeatures& features);
inline double Confidence(const ConfidenceFeatures& features) {
  return Confidence(DefaultConfidenceModel(), features);
}

struct ConfidenceSample {
  ConfidenceFeatures features;
  bool right = false;
};

// Maximum likelihood with a small ridge penalty, by projected Newton steps that keep every
// weight on its side of zero (kSigns). Deterministic; an empty set gives the zero model (0.5).
ConfidenceModel FitConfidenceModel(const std::vector<ConfidenceSample>& samples,
                                   double ridge = 1e-3);

// Expected calibration error over `bins` equal-width bins of confidence, and each bin's count,
// mean confidence and share right (for a reliability diagram).
struct CalibrationBin {
  int count = 0;
  double mean_confidence = 0;
  double share_right = 0;
};
struct Calibration {
  double expected_error = 0;
  std::vector<CalibrationBin> bins;
};
Calibration MeasureCalibration(const std::vector<double>& confidences,
                               const std::vector<bool>& right, int bins = 10);

}  // namespace afford
