#include "core/recognition/confidence.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace afford {
namespace {

constexpr int kParams = kConfidenceTerms + 1;  // the bias last

double Sigmoid(double z) {
  return z >= 0 ? 1 / (1 + std::exp(-z)) : std::exp(z) / (1 + std::exp(z));
}

Eigen::Matrix<double, kParams, 1> Row(const ConfidenceFeatures& f) {
  Eigen::Matrix<double, kParams, 1> x;
  const std::array<double, kConfidenceTerms> in = ConfidenceInputs(f);
  for (int i = 0; i < kConfidenceTerms; ++i) x[i] = in[i];
  x[kConfidenceTerms] = 1;
  return x;
}

// Negative log-likelihood plus the ridge penalty (not on the bias).
double Objective(const std::vector<ConfidenceSample>& samples,
                 const Eigen::Matrix<double, kParams, 1>& w, double ridge) {
  double loss = 0;
  for (const ConfidenceSample& s : samples) {
    const double z = Row(s.features).dot(w);
    // log(1 + e^z) - y z, computed without overflow.
    const double softplus = z > 0 ? z + std::log1p(std::exp(-z)) : std::log1p(std::exp(z));
    loss += softplus - (s.right ? z : 0);
  }
  return loss + ridge * w.head<kConfidenceTerms>().squaredNorm();
}

// A weight that its sign forbids is set to zero.
void Project(Eigen::Matrix<double, kParams, 1>& w) {
  for (int i = 0; i < kConfidenceTerms; ++i) {
    if (ConfidenceModel::kSigns[i] * w[i] < 0) w[i] = 0;
  }
}

}  // namespace

std::array<double, kConfidenceTerms> ConfidenceInputs(const ConfidenceFeatures& f) {
  // A share near 1 is read on a log scale of what is left over: 1% of the model contradicted
  // is much better evidence than 5%, and 40% hardly worse than 30%.
  auto left_over = [](double share) {
    return -std::log(kShareFloor + 1 - std::clamp(share, 0.0, 1.0));
  };
  return {left_over(f.model_support), left_over(f.cluster_explained), f.score_margin,
          f.rmse_to_noise, f.extents_mismatch};
}

double Confidence(const ConfidenceModel& model, const ConfidenceFeatures& features) {
  const std::array<double, kConfidenceTerms> in = ConfidenceInputs(features);
  double z = model.bias;
  for (int i = 0; i < kConfidenceTerms; ++i) {
    // A weight of the wrong sign is read as zero: the answer stays monotone whatever it holds.
    const double w = ConfidenceModel::kSigns[i] * model.weights[i] < 0 ? 0 : model.weights[i];
    z += w * (std::isfinite(in[i]) ? in[i] : 0);
  }
  return Sigmoid(z);
}

ConfidenceModel FitConfidenceModel(const std::vector<ConfidenceSample>& samples, double ridge) {
  Eigen::Matrix<double, kParams, 1> w = Eigen::Matrix<double, kParams, 1>::Zero();
  if (!samples.empty()) {
    double objective = Objective(samples, w, ridge);
    for (int iteration = 0; iteration < 100; ++iteration) {
      Eigen::Matrix<double, kParams, 1> gradient = Eigen::Matrix<double, kParams, 1>::Zero();
      Eigen::Matrix<double, kParams, kParams> hessian =
          Eigen::Matrix<double, kParams, kParams>::Zero();
      for (const ConfidenceSample& s : samples) {
        const Eigen::Matrix<double, kParams, 1> x = Row(s.features);
        const double p = Sigmoid(x.dot(w));
        gradient += (p - (s.right ? 1.0 : 0.0)) * x;
        hessian += std::max(p * (1 - p), 1e-9) * x * x.transpose();
      }
      for (int i = 0; i < kConfidenceTerms; ++i) {
        gradient[i] += 2 * ridge * w[i];
        hessian(i, i) += 2 * ridge;
      }
      hessian.diagonal().array() += 1e-9;
      // Active set: a weight held at zero that the gradient pushes across zero stays there.
      std::array<bool, kParams> free{};
      for (int i = 0; i < kParams; ++i) {
        free[i] =
            i == kConfidenceTerms || w[i] != 0 || ConfidenceModel::kSigns[i] * -gradient[i] > 0;
      }
      Eigen::Matrix<double, kParams, kParams> h = hessian;
      Eigen::Matrix<double, kParams, 1> g = gradient;
      for (int i = 0; i < kParams; ++i) {
        if (free[i]) continue;
        h.row(i).setZero();
        h.col(i).setZero();
        h(i, i) = 1;
        g[i] = 0;
      }
      const Eigen::Matrix<double, kParams, 1> step = h.ldlt().solve(g);
      double t = 1;
      bool improved = false;
      for (int halving = 0; halving < 30; ++halving, t /= 2) {
        Eigen::Matrix<double, kParams, 1> next = w - t * step;
        Project(next);
        const double value = Objective(samples, next, ridge);
        if (value < objective - 1e-12) {
          w = next;
          improved = objective - value > 1e-10 * std::max(1.0, objective);
          objective = value;
          break;
        }
      }
      if (!improved) break;
    }
  }
  ConfidenceModel model;
  for (int i = 0; i < kConfidenceTerms; ++i) model.weights[i] = w[i];
  model.bias = w[kConfidenceTerms];
  return model;
}

Calibration MeasureCalibration(const std::vector<double>& confidences,
                               const std::vector<bool>& right, int bins) {
  Calibration out;
  bins = std::max(bins, 1);
  out.bins.resize(bins);
  const size_t n = std::min(confidences.size(), right.size());
  for (size_t i = 0; i < n; ++i) {
    const double c = std::clamp(confidences[i], 0.0, 1.0);
    CalibrationBin& bin = out.bins[std::min(bins - 1, static_cast<int>(c * bins))];
    ++bin.count;
    bin.mean_confidence += c;
    bin.share_right += right[i] ? 1 : 0;
  }
  for (CalibrationBin& bin : out.bins) {
    if (bin.count == 0) continue;
    bin.mean_confidence /= bin.count;
    bin.share_right /= bin.count;
    out.expected_error +=
        bin.count * std::abs(bin.mean_confidence - bin.share_right) / static_cast<double>(n);
  }
  return out;
}

const ConfidenceModel& DecisionConfidenceModel() {
  // Fitted by `bench/confidence_eval fit SAMPLES --world all` on the 1801 answers of both
  // worlds' scenes of seeds 11-20 as served before the size check (docs/confidence.md); checked
  // on other seeds, across the worlds and on recall_eval's settings.
  static const ConfidenceModel model{-4.5483, {0.7315, 1.2204, 6.9680, -0.7724, -5.0716}};
  return model;
}

const ConfidenceModel& DefaultConfidenceModel() {
  // Fitted by `bench/confidence_eval fit SAMPLES --world all` on the 1116 answers that both
  // worlds' scenes of seeds 11-20 give with the size check (docs/confidence.md); checked on
  // other seeds, across the worlds and on scenes with held-out look-alikes.
  static const ConfidenceModel model{-4.7117, {1.0200, 1.0117, 7.7848, -0.7082, -3.0440}};
  return model;
}

}  // namespace afford
