#include "core/affordance/affordance_learning.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/ml.hpp>
#include <thread>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "core/geometry/surface_sampling.h"

namespace afford {

// One fitted binary classifier: which features it reads, how they are standardised, and the
// OpenCV model (or a constant answer when its training targets had one class only).
class AffordanceClassifier {
 public:
  Affordance affordance = Affordance::kRollable;
  FeatureSpec spec;
  std::vector<PoseDescriptor> blocks;  // concatenated in this order
  ClassifierKind kind = ClassifierKind::kSvm;
  std::string params;
  std::optional<bool> constant;
  std::vector<float> mean, scale;  // standardised feature = (raw - mean) * scale
  cv::Ptr<cv::ml::StatModel> model;
};

namespace {

constexpr int kSetFormatVersion = 1;

struct GridPoint {
  double c = 0, gamma = 0;        // SVM
  int weak_count = 0, depth = 0;  // boost, forest
  int min_samples = 0;
  std::string Describe(ClassifierKind kind) const {
    switch (kind) {
      case ClassifierKind::kSvm:
        return absl::StrFormat("rbf C=%g gamma=%.3g", c, gamma);
      case ClassifierKind::kBoost:
        return absl::StrFormat("gentle-adaboost weak=%d depth=%d", weak_count, depth);
      case ClassifierKind::kRandomForest:
        return absl::StrFormat("trees=%d depth=%d min_samples=%d", weak_count, depth, min_samples);
      case ClassifierKind::kComputed:
        return "threshold 0.5";
    }
    return "";
  }
};

// Parameter grids. Features are standardised and each descriptor block is scaled to unit
// total variance, so the RBF width is relative to the number of blocks.
std::vector<GridPoint> Grid(ClassifierKind kind, int blocks) {
  std::vector<GridPoint> grid;
  switch (kind) {
    case ClassifierKind::kSvm:
      for (double c : {0.3, 3.0, 30.0, 300.0}) {
        for (double g : {0.1, 0.5, 2.0}) grid.push_back({c, g / blocks, 0, 0, 0});
      }
      break;
    case ClassifierKind::kBoost:
      // OpenCV's boosting scans every feature at every split: the grid is kept small (it
      // dominates training time on the 2048-value spin image).
      grid.push_back({0, 0, 100, 1, 0});
      grid.push_back({0, 0, 50, 2, 0});
      break;
    case ClassifierKind::kRandomForest:
      grid.push_back({0, 0, 100, 8, 2});
      grid.push_back({0, 0, 100, 20, 1});
      break;
    case ClassifierKind::kComputed:
      grid.push_back({});
      break;
  }
  return grid;
}

absl::Status CvError(const cv::Exception& e, const std::string& what) {
  return absl::InternalError(absl::StrCat(what, ": OpenCV: ", e.what()));
}

// Raw features of one pose under `blocks`, concatenated, as `affordance`'s classifier reads
// them (the evidence's posture only for affordances of use).
absl::StatusOr<std::vector<float>> RawFeatures(const PoseFeatures& features,
                                               const std::vector<PoseDescriptor>& blocks,
                                               Affordance affordance) {
  std::vector<float> row;
  for (PoseDescriptor d : blocks) {
    const std::vector<float>& v = features[static_cast<int>(d)];
    if (v.empty()) {
      return absl::FailedPreconditionError(
          absl::StrCat("descriptor ", PoseDescriptorName(d), " was not computed for the pose"));
    }
    const bool without_posture = d == PoseDescriptor::kEvidence && !ReadsPosture(affordance) &&
                                 v.size() >= static_cast<size_t>(kPostureFeatureCount);
    row.insert(row.end(), v.begin(), without_posture ? v.end() - kPostureFeatureCount : v.end());
  }
  return row;
}

// Mean and scale from the rows `use` of `raw`: per feature 1/std, times 1/sqrt(block size)
// so that every block carries the same total variance. Constant features get scale 0.
void FitStandardisation(const cv::Mat& raw, const std::vector<int>& use,
                        const std::vector<int>& block_sizes, std::vector<float>* mean,
                        std::vector<float>* scale) {
  const int dims = raw.cols;
  mean->assign(dims, 0);
  scale->assign(dims, 0);
  std::vector<double> sum(dims, 0), sum_sq(dims, 0);
  for (int r : use) {
    const float* row = raw.ptr<float>(r);
    for (int j = 0; j < dims; ++j) {
      sum[j] += row[j];
      sum_sq[j] += static_cast<double>(row[j]) * row[j];
    }
  }
  const double n = static_cast<double>(use.size());
  int j = 0;
  for (int size : block_sizes) {
    const double block_weight = 1.0 / std::sqrt(static_cast<double>(size));
    for (int k = 0; k < size; ++k, ++j) {
      const double m = sum[j] / n;
      const double var = std::max(0.0, sum_sq[j] / n - m * m);
      (*mean)[j] = static_cast<float>(m);
      (*scale)[j] = var > 1e-18 ? static_cast<float>(block_weight / std::sqrt(var)) : 0.0f;
    }
  }
}

cv::Mat Standardise(const cv::Mat& raw, const std::vector<int>& rows,
                    const std::vector<float>& mean, const std::vector<float>& scale) {
  cv::Mat out(static_cast<int>(rows.size()), raw.cols, CV_32F);
  for (size_t i = 0; i < rows.size(); ++i) {
    const float* in = raw.ptr<float>(rows[i]);
    float* o = out.ptr<float>(static_cast<int>(i));
    for (int j = 0; j < raw.cols; ++j) o[j] = (in[j] - mean[j]) * scale[j];
  }
  return out;
}

cv::Ptr<cv::ml::StatModel> MakeModel(ClassifierKind kind, const GridPoint& g, double w0,
                                     double w1) {
  switch (kind) {
    case ClassifierKind::kSvm: {
      auto svm = cv::ml::SVM::create();
      svm->setType(cv::ml::SVM::C_SVC);
      svm->setKernel(cv::ml::SVM::RBF);
      svm->setC(g.c);
      svm->setGamma(g.gamma);
      svm->setClassWeights((cv::Mat_<double>(2, 1) << w0, w1));
      svm->setTermCriteria(
          cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS, 10000, 1e-6));
      return svm;
    }
    case ClassifierKind::kBoost: {
      auto boost = cv::ml::Boost::create();
      // Gentle AdaBoost: bounded weak responses. Real AdaBoost's unbounded ones drive every
      // weight to zero once a weak tree separates the (small) training set, after which
      // OpenCV asserts (sumw > 0) or answers 0 everywhere.
      boost->setBoostType(cv::ml::Boost::GENTLE);
      boost->setWeightTrimRate(0);
      boost->setWeakCount(g.weak_count);
      boost->setMaxDepth(g.depth);
      boost->setUseSurrogates(false);
      boost->setCVFolds(0);
      boost->setPriors((cv::Mat_<float>(1, 2) << static_cast<float>(w0), static_cast<float>(w1)));
      return boost;
    }
    case ClassifierKind::kRandomForest: {
      auto forest = cv::ml::RTrees::create();
      forest->setMaxDepth(g.depth);
      forest->setMinSampleCount(g.min_samples);
      forest->setCVFolds(0);
      forest->setUseSurrogates(false);
      forest->setCalculateVarImportance(false);
      forest->setPriors((cv::Mat_<float>(1, 2) << static_cast<float>(w0), static_cast<float>(w1)));
      forest->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER, g.weak_count, 0));
      return forest;
    }
    case ClassifierKind::kComputed:
      break;
  }
  return nullptr;
}

// Probability of class 1 for standardised rows.
double ProbabilityAvailable(const AffordanceClassifier& c, const cv::Mat& row) {
  if (c.constant.has_value()) return *c.constant ? 1.0 : 0.0;
  // The evidence block leads with the computed probabilities, in core order (identity
  // standardisation).
  if (c.kind == ClassifierKind::kComputed) return row.at<float>(0, static_cast<int>(c.affordance));
  const float label = c.model->predict(row);
  const bool positive = label > 0.5f;
  if (c.kind == ClassifierKind::kRandomForest) {
    cv::Mat votes;
    c.model.dynamicCast<cv::ml::RTrees>()->getVotes(row, votes, 0);
    // Row 0 holds the class labels, row 1 the votes.
    double yes = 0, total = 0;
    for (int j = 0; j < votes.cols; ++j) {
      const double v = votes.at<int>(1, j);
      total += v;
      if (votes.at<int>(0, j) == 1) yes += v;
    }
    return total > 0 ? yes / total : (positive ? 1.0 : 0.0);
  }
  // SVM: the decision value is a margin (support vectors at 1); Gentle AdaBoost: a sum of
  // weak responses in [-1, 1], read as half the log odds. The sign convention of OpenCV's raw
  // output differs by model, so take the side from the label.
  const int flags = c.kind == ClassifierKind::kBoost
                        ? cv::ml::DTrees::PREDICT_SUM | cv::ml::StatModel::RAW_OUTPUT
                        : cv::ml::StatModel::RAW_OUTPUT;
  const double raw = std::abs(c.model->predict(row, cv::noArray(), flags));
  const double margin = positive ? raw : -raw;
  const double p = 1.0 / (1.0 + std::exp(-2.0 * margin));
  // A zero margin: the label decides the side of 0.5 (callers threshold at >= 0.5).
  return positive ? p : std::min(p, std::nextafter(0.5, 0.0));
}

struct Dataset {
  uint64_t seed = 1;        // for the forests' random feature choice
  cv::Mat raw;              // all examples with a target, raw features
  std::vector<int> labels;  // 0 / 1
  std::vector<int64_t> groups;
  std::vector<int> block_sizes;
};

absl::StatusOr<std::shared_ptr<AffordanceClassifier>> Fit(const Dataset& data,
                                                          const std::vector<int>& rows,
                                                          Affordance affordance,
                                                          const FeatureSpec& spec,
                                                          const std::vector<PoseDescriptor>& blocks,
                                                          ClassifierKind kind, const GridPoint& g) {
  auto c = std::make_shared<AffordanceClassifier>();
  c->affordance = affordance;
  c->spec = spec;
  c->blocks = blocks;
  c->kind = kind;
  c->params = g.Describe(kind);
  if (kind == ClassifierKind::kComputed) {
    c->mean.assign(data.raw.cols, 0.0f);
    c->scale.assign(data.raw.cols, 1.0f);
    return c;
  }
  int positives = 0;
  for (int r : rows) positives += data.labels[r];
  const int n = static_cast<int>(rows.size());
  FitStandardisation(data.raw, rows, data.block_sizes, &c->mean, &c->scale);
  if (positives == 0 || positives == n) {
    c->constant = positives > 0;
    c->params = "constant";
    return c;
  }
  const cv::Mat x = Standardise(data.raw, rows, c->mean, c->scale);
  cv::Mat y(n, 1, CV_32S);
  for (int i = 0; i < n; ++i) y.at<int>(i) = data.labels[rows[i]];
  // Inverse class frequency: both classes weigh the same in total.
  const double w0 = n / (2.0 * (n - positives)), w1 = n / (2.0 * positives);
  try {
    // Random forests draw from OpenCV's thread-local generator: seed it per fit, so results
    // do not depend on which worker thread ran the candidate.
    cv::theRNG().state = data.seed * 0x9e3779b97f4a7c15ULL + 1;
    c->model = MakeModel(kind, g, w0, w1);
    if (!c->model->train(cv::ml::TrainData::create(x, cv::ml::ROW_SAMPLE, y))) {
      return absl::InternalError(absl::StrCat("OpenCV ", ClassifierKindName(kind),
                                              " training failed for ", AffordanceName(affordance)));
    }
  } catch (const cv::Exception& e) {
    return CvError(e, absl::StrCat("training ", ClassifierKindName(kind)));
  }
  return c;
}

double PredictRow(const AffordanceClassifier& c, const cv::Mat& raw, int r) {
  cv::Mat row(1, raw.cols, CV_32F);
  const float* in = raw.ptr<float>(r);
  float* o = row.ptr<float>(0);
  for (int j = 0; j < raw.cols; ++j) o[j] = (in[j] - c.mean[j]) * c.scale[j];
  return ProbabilityAvailable(c, row);
}

// Stratified group folds: groups with any positive and groups without are each shuffled and
// dealt round robin, so every fold gets both kinds where possible.
std::vector<int> AssignFolds(const Dataset& data, int folds, uint64_t seed) {
  std::vector<int64_t> groups = data.groups;
  std::sort(groups.begin(), groups.end());
  groups.erase(std::unique(groups.begin(), groups.end()), groups.end());
  std::vector<int64_t> with_positive, without;
  for (int64_t g : groups) {
    bool pos = false;
    for (size_t i = 0; i < data.groups.size(); ++i) pos |= data.groups[i] == g && data.labels[i];
    (pos ? with_positive : without).push_back(g);
  }
  SplitMix64 rng(seed);
  auto shuffle = [&rng](std::vector<int64_t>& v) {
    for (size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.Next() % i]);
  };
  shuffle(with_positive);
  shuffle(without);
  std::vector<std::pair<int64_t, int>> fold_of;
  int next = 0;
  for (auto* list : {&with_positive, &without}) {
    for (int64_t g : *list) fold_of.emplace_back(g, next++ % folds);
  }
  std::vector<int> out(data.groups.size());
  for (size_t i = 0; i < data.groups.size(); ++i) {
    for (const auto& [g, f] : fold_of) {
      if (g == data.groups[i]) out[i] = f;
    }
  }
  return out;
}

struct CvScore {
  double accuracy = 0, balanced = 0;
};

absl::StatusOr<CvScore> CrossValidate(const Dataset& data, const std::vector<int>& fold, int folds,
                                      Affordance affordance, const FeatureSpec& spec,
                                      const std::vector<PoseDescriptor>& blocks,
                                      ClassifierKind kind, const GridPoint& g) {
  int correct = 0, tp = 0, tn = 0, pos = 0, neg = 0;
  for (int f = 0; f < folds; ++f) {
    std::vector<int> train, test;
    for (size_t i = 0; i < fold.size(); ++i) (fold[i] == f ? test : train).push_back(i);
    if (test.empty() || train.empty()) continue;
    ASSIGN_OR_RETURN(auto c, Fit(data, train, affordance, spec, blocks, kind, g));
    for (int r : test) {
      const bool predicted = PredictRow(*c, data.raw, r) >= 0.5;
      const bool truth = data.labels[r] == 1;
      correct += predicted == truth;
      (truth ? pos : neg) += 1;
      if (truth && predicted) ++tp;
      if (!truth && !predicted) ++tn;
    }
  }
  CvScore s;
  const int n = pos + neg;
  s.accuracy = n > 0 ? static_cast<double>(correct) / n : 0;
  const double tpr = pos > 0 ? static_cast<double>(tp) / pos : 1;
  const double tnr = neg > 0 ? static_cast<double>(tn) / neg : 1;
  s.balanced = (tpr + tnr) / 2;
  return s;
}

}  // namespace

std::string ClassifierKindName(ClassifierKind kind) {
  switch (kind) {
    case ClassifierKind::kSvm:
      return "svm";
    case ClassifierKind::kBoost:
      return "boost";
    case ClassifierKind::kRandomForest:
      return "rf";
    case ClassifierKind::kComputed:
      return "computed";
  }
  return "svm";
}

absl::StatusOr<ClassifierKind> ParseClassifierKind(std::string_view name) {
  for (ClassifierKind k : kAllClassifierKinds) {
    if (ClassifierKindName(k) == name) return k;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown classifier '", std::string(name), "'; expected svm, boost, rf"));
}

namespace {
absl::StatusOr<ClassifierKind> ParseStoredKind(std::string_view name) {
  if (name == "computed") return ClassifierKind::kComputed;
  return ParseClassifierKind(name);
}
}  // namespace

std::string FeatureSpec::Name() const {
  return combined ? "combined" : std::string(PoseDescriptorName(descriptor));
}

ClassifierSet::ClassifierSet() = default;
ClassifierSet::~ClassifierSet() = default;
ClassifierSet::ClassifierSet(ClassifierSet&&) noexcept = default;
ClassifierSet& ClassifierSet::operator=(ClassifierSet&&) noexcept = default;

bool ClassifierSet::Has(Affordance affordance) const {
  return classifiers_[static_cast<int>(affordance)] != nullptr;
}

absl::StatusOr<double> PredictWith(const AffordanceClassifier& c, const PoseFeatures& features) {
  ASSIGN_OR_RETURN(const std::vector<float> raw, RawFeatures(features, c.blocks, c.affordance));
  if (raw.size() != c.mean.size()) {
    return absl::FailedPreconditionError(
        absl::StrCat("classifier for ", AffordanceName(c.affordance), " reads ", c.mean.size(),
                     " features; the pose has ", raw.size(), " (descriptor parameters changed?)"));
  }
  cv::Mat row(1, static_cast<int>(raw.size()), CV_32F);
  for (size_t j = 0; j < raw.size(); ++j) row.at<float>(0, j) = (raw[j] - c.mean[j]) * c.scale[j];
  try {
    return ProbabilityAvailable(c, row);
  } catch (const cv::Exception& e) {
    return CvError(e, "predicting");
  }
}

absl::StatusOr<double> ClassifierSet::PredictAvailable(Affordance affordance,
                                                       const PoseFeatures& features) const {
  const auto& c = classifiers_[static_cast<int>(affordance)];
  if (c == nullptr) {
    return absl::NotFoundError(
        absl::StrCat("no classifier for ", AffordanceName(affordance), " (no labelled examples)"));
  }
  return PredictWith(*c, features);
}

std::vector<PoseDescriptor> ClassifierSet::RequiredDescriptors() const {
  std::vector<PoseDescriptor> out;
  for (const auto& c : classifiers_) {
    if (c == nullptr) continue;
    for (PoseDescriptor d : c->blocks) {
      if (std::find(out.begin(), out.end(), d) == out.end()) out.push_back(d);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

absl::StatusOr<std::string> ClassifierSet::Serialize() const {
  try {
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "format_version" << kSetFormatVersion;
    fs << "classifiers"
       << "[";
    for (const auto& c : classifiers_) {
      if (c == nullptr) continue;
      fs << "{";
      fs << "affordance" << std::string(AffordanceName(c->affordance));
      fs << "descriptor" << c->spec.Name();
      std::vector<int> blocks;
      for (PoseDescriptor d : c->blocks) blocks.push_back(static_cast<int>(d));
      fs << "blocks" << blocks;
      fs << "kind" << std::string(ClassifierKindName(c->kind));
      fs << "params" << c->params;
      fs << "constant" << (c->constant.has_value() ? (*c->constant ? 1 : 0) : -1);
      fs << "mean" << c->mean << "scale" << c->scale;
      if (c->model) {
        fs << "model"
           << "{";
        c->model->write(fs);
        fs << "}";
      }
      fs << "}";
    }
    fs << "]";
    fs << "selected"
       << "[";
    for (const CandidateMetrics& m : selected_) {
      fs << "{"
         << "affordance" << std::string(AffordanceName(m.affordance)) << "descriptor"
         << m.descriptor << "kind" << std::string(ClassifierKindName(m.classifier)) << "params"
         << m.params << "cv_accuracy" << m.cv_accuracy << "cv_balanced_accuracy"
         << m.cv_balanced_accuracy << "examples" << m.examples << "positives" << m.positives << "}";
    }
    fs << "]";
    return fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    return CvError(e, "serialising classifiers");
  }
}

absl::StatusOr<ClassifierSet> ClassifierSet::Deserialize(const std::string& text) {
  auto damaged = [](const std::string& why) {
    return absl::DataLossError(absl::StrCat("stored classifier set is damaged: ", why));
  };
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    if (!fs.isOpened()) return damaged("not a FileStorage document");
    if (static_cast<int>(fs["format_version"]) != kSetFormatVersion) {
      return damaged("unknown format version");
    }
    ClassifierSet set;
    for (const cv::FileNode& node : fs["classifiers"]) {
      auto c = std::make_shared<AffordanceClassifier>();
      ASSIGN_OR_RETURN(c->affordance,
                       ParseAffordance(static_cast<std::string>(node["affordance"])));
      const std::string descriptor = node["descriptor"];
      c->spec.combined = descriptor == "combined";
      if (!c->spec.combined) {
        ASSIGN_OR_RETURN(c->spec.descriptor, ParsePoseDescriptor(descriptor));
      }
      std::vector<int> blocks;
      node["blocks"] >> blocks;
      for (int b : blocks) {
        if (b < 0 || b >= kPoseDescriptorCount) return damaged("descriptor index out of range");
        c->blocks.push_back(static_cast<PoseDescriptor>(b));
      }
      ASSIGN_OR_RETURN(c->kind, ParseStoredKind(static_cast<std::string>(node["kind"])));
      c->params = static_cast<std::string>(node["params"]);
      const int constant = node["constant"];
      if (constant >= 0) c->constant = constant == 1;
      node["mean"] >> c->mean;
      node["scale"] >> c->scale;
      if (c->mean.size() != c->scale.size()) return damaged("standardisation sizes differ");
      if (!c->constant.has_value() && c->kind != ClassifierKind::kComputed) {
        switch (c->kind) {
          case ClassifierKind::kSvm:
            c->model = cv::ml::SVM::create();
            break;
          case ClassifierKind::kBoost:
            c->model = cv::ml::Boost::create();
            break;
          case ClassifierKind::kRandomForest:
            c->model = cv::ml::RTrees::create();
            break;
          case ClassifierKind::kComputed:
            break;
        }
        c->model->read(node["model"]);
        if (!c->model->isTrained()) return damaged("a classifier has no trained model");
      }
      set.classifiers_[static_cast<int>(c->affordance)] = std::move(c);
    }
    for (const cv::FileNode& node : fs["selected"]) {
      CandidateMetrics m;
      ASSIGN_OR_RETURN(m.affordance, ParseAffordance(static_cast<std::string>(node["affordance"])));
      m.descriptor = static_cast<std::string>(node["descriptor"]);
      ASSIGN_OR_RETURN(m.classifier, ParseStoredKind(static_cast<std::string>(node["kind"])));
      m.params = static_cast<std::string>(node["params"]);
      m.cv_accuracy = node["cv_accuracy"];
      m.cv_balanced_accuracy = node["cv_balanced_accuracy"];
      m.examples = node["examples"];
      m.positives = node["positives"];
      m.selected = true;
      set.selected_.push_back(m);
    }
    return set;
  } catch (const cv::Exception& e) {
    return damaged(e.what());
  }
}

struct ClassifierSetBuilder {
  static void Put(ClassifierSet& set, std::shared_ptr<const AffordanceClassifier> c,
                  const CandidateMetrics& m) {
    set.classifiers_[static_cast<int>(m.affordance)] = std::move(c);
    set.selected_.push_back(m);
  }
};

namespace {

// The examples of one affordance under one feature spec.
absl::StatusOr<Dataset> BuildDataset(const std::vector<TrainingExample>& examples,
                                     Affordance affordance, const FeatureSpec& spec,
                                     const std::vector<PoseDescriptor>& blocks) {
  const int a = static_cast<int>(affordance);
  std::vector<const TrainingExample*> usable;
  for (const TrainingExample& e : examples) {
    if (e.target[a].has_value()) usable.push_back(&e);
  }
  Dataset data;
  for (PoseDescriptor d : blocks) {
    if (usable.empty()) {
      data.block_sizes.push_back(0);
      continue;
    }
    ASSIGN_OR_RETURN(const std::vector<float> block,
                     RawFeatures(usable[0]->features, {d}, affordance));
    data.block_sizes.push_back(static_cast<int>(block.size()));
  }
  const int dims = std::accumulate(data.block_sizes.begin(), data.block_sizes.end(), 0);
  data.raw = cv::Mat(static_cast<int>(usable.size()), std::max(dims, 1), CV_32F, cv::Scalar(0));
  for (size_t i = 0; i < usable.size(); ++i) {
    ASSIGN_OR_RETURN(const std::vector<float> row,
                     RawFeatures(usable[i]->features, blocks, affordance));
    if (static_cast<int>(row.size()) != dims) {
      return absl::InvalidArgumentError(absl::StrCat("descriptor ", spec.Name(), " has ",
                                                     row.size(), " values in one example and ",
                                                     dims, " in another"));
    }
    std::copy(row.begin(), row.end(), data.raw.ptr<float>(static_cast<int>(i)));
    data.labels.push_back(*usable[i]->target[a] ? 1 : 0);
    data.groups.push_back(usable[i]->group);
  }
  return data;
}

// Standard error of a balanced accuracy b measured on `positives` and `examples - positives`
// examples: half the root of the two rates' binomial variances, each taken at b.
double BalancedStandardError(const CandidateMetrics& m) {
  const double b = std::clamp(m.cv_balanced_accuracy, 0.0, 1.0);
  const int pos = std::max(1, m.positives), neg = std::max(1, m.examples - m.positives);
  return 0.5 * std::sqrt(b * (1 - b) / pos + b * (1 - b) / neg);
}

struct CandidateTask {
  Affordance affordance;
  FeatureSpec spec;
  std::vector<PoseDescriptor> blocks;
  ClassifierKind kind;
};

struct CandidateOutcome {
  std::optional<CandidateMetrics> metrics;  // nullopt: the affordance has no usable example
  std::shared_ptr<const AffordanceClassifier> fitted;
  absl::Status status;
};

// Cross-validates the grid of one candidate and fits the chosen point on all its examples.
// A grid point on which OpenCV fails (it asserts on some degenerate splits) is skipped; a
// candidate whose every point fails scores 0 and says why in its params.
CandidateOutcome RunCandidate(const std::vector<TrainingExample>& examples,
                              const CandidateTask& task, const TrainingOptions& options) {
  CandidateOutcome out;
  absl::StatusOr<Dataset> data = BuildDataset(examples, task.affordance, task.spec, task.blocks);
  if (!data.ok()) {
    out.status = data.status();
    return out;
  }
  if (data->labels.empty()) return out;
  data->seed = options.seed;
  std::vector<int64_t> distinct = data->groups;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  const int folds = std::min<int>(options.folds, static_cast<int>(distinct.size()));
  const std::vector<int> fold =
      AssignFolds(*data, std::max(folds, 1), options.seed + static_cast<int>(task.affordance));
  std::vector<int> all(data->labels.size());
  std::iota(all.begin(), all.end(), 0);

  CandidateMetrics m;
  m.affordance = task.affordance;
  m.descriptor = task.spec.Name();
  m.classifier = task.kind;
  m.examples = static_cast<int>(all.size());
  m.positives = std::accumulate(data->labels.begin(), data->labels.end(), 0);
  const std::vector<GridPoint> grid = Grid(task.kind, static_cast<int>(task.blocks.size()));
  GridPoint chosen = grid[grid.size() / 2];
  if (m.positives == 0 || m.positives == m.examples) {
    m.params = "constant";
    m.cv_accuracy = 1;
    m.cv_balanced_accuracy = 1;
  } else if (folds < 2) {
    // One model only: nothing to validate on; take the grid's middle and say so.
    m.params = chosen.Describe(task.kind) + " (not cross-validated: one model)";
  } else {
    CvScore best{-1, -1};
    std::string last_error;
    for (const GridPoint& g : grid) {
      absl::StatusOr<CvScore> s =
          CrossValidate(*data, fold, folds, task.affordance, task.spec, task.blocks, task.kind, g);
      if (!s.ok()) {
        last_error = std::string(s.status().message());
        continue;
      }
      if (s->accuracy > best.accuracy ||
          (s->accuracy == best.accuracy && s->balanced > best.balanced)) {
        best = *s;
        chosen = g;
      }
    }
    if (best.accuracy < 0) {
      m.params = "failed: " + last_error;
      out.metrics = m;
      return out;
    }
    m.params = chosen.Describe(task.kind);
    m.cv_accuracy = best.accuracy;
    m.cv_balanced_accuracy = best.balanced;
  }
  absl::StatusOr<std::shared_ptr<AffordanceClassifier>> fitted =
      Fit(*data, all, task.affordance, task.spec, task.blocks, task.kind, chosen);
  if (fitted.ok()) {
    out.fitted = *std::move(fitted);
  } else {
    m.params = "failed: " + std::string(fitted.status().message());
    m.cv_accuracy = 0;
    m.cv_balanced_accuracy = 0;
  }
  out.metrics = m;
  return out;
}

}  // namespace

std::vector<int> SelectTrainingPoses(const std::vector<double>& probabilities,
                                     const PoseSelection& selection) {
  std::vector<int> order(probabilities.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return probabilities[a] > probabilities[b]; });
  std::vector<int> out;
  double covered = 0;
  for (int i : order) {
    if (!out.empty() &&
        (covered >= selection.coverage || static_cast<int>(out.size()) >= selection.max_poses)) {
      break;
    }
    out.push_back(i);
    covered += probabilities[i];
  }
  std::sort(out.begin(), out.end());
  return out;
}

absl::StatusOr<TrainingResult> TrainClassifiers(const std::vector<TrainingExample>& examples,
                                                const TrainingOptions& options,
                                                const TrainingProgress& progress,
                                                const std::atomic<bool>* cancel) {
  if (examples.empty()) return absl::InvalidArgumentError("no training examples");
  if (options.folds < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("cross-validation needs at least 2 folds; got ", options.folds));
  }
  if (options.descriptors.empty() || options.classifiers.empty()) {
    return absl::InvalidArgumentError("training needs at least one descriptor and classifier");
  }
  std::vector<FeatureSpec> specs;
  for (PoseDescriptor d : options.descriptors) specs.push_back({false, d});
  if (options.combined_descriptor && options.descriptors.size() > 1) specs.push_back({true, {}});
  std::vector<CandidateTask> tasks;
  for (Affordance affordance : kAllAffordances) {
    for (const FeatureSpec& spec : specs) {
      const std::vector<PoseDescriptor> blocks =
          spec.combined ? options.descriptors : std::vector<PoseDescriptor>{spec.descriptor};
      for (ClassifierKind kind : options.classifiers) {
        tasks.push_back({affordance, spec, blocks, kind});
      }
    }
    if (std::find(options.descriptors.begin(), options.descriptors.end(),
                  PoseDescriptor::kEvidence) != options.descriptors.end()) {
      tasks.push_back({affordance,
                       {false, PoseDescriptor::kEvidence},
                       {PoseDescriptor::kEvidence},
                       ClassifierKind::kComputed});
    }
  }

  // Candidates are independent: run them on a few workers, each taking the next task.
  std::vector<CandidateOutcome> outcomes(tasks.size());
  std::atomic<size_t> next{0};
  std::atomic<int> finished{0};
  std::atomic<bool> stopped{false};
  std::mutex progress_mutex;
  auto worker = [&] {
    for (size_t i; (i = next++) < tasks.size();) {
      if (stopped.load() || (cancel != nullptr && cancel->load())) {
        stopped = true;
        return;
      }
      outcomes[i] = RunCandidate(examples, tasks[i], options);
      if (!outcomes[i].status.ok()) stopped = true;
      const int done = ++finished;
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(static_cast<double>(done) / (tasks.size() + 1),
                 absl::StrCat(AffordanceName(tasks[i].affordance), " / ", tasks[i].spec.Name(),
                              " / ", ClassifierKindName(tasks[i].kind)));
      }
    }
  };
  const int threads = std::max(1, std::min<int>(options.threads, static_cast<int>(tasks.size())));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (cancel != nullptr && cancel->load()) return absl::CancelledError("training cancelled");
  for (const CandidateOutcome& o : outcomes) RETURN_IF_ERROR(o.status);

  // Selection by validation balanced accuracy (the paper ranks by accuracy, but with few
  // positives a classifier that always answers "not available" scores high accuracy), then
  // accuracy.
  auto rank = [](const CandidateMetrics& m) {
    return std::make_tuple(m.cv_balanced_accuracy, m.cv_accuracy);
  };
  TrainingResult result;
  std::array<int, kAffordanceCount> best;
  best.fill(-1);
  for (size_t i = 0; i < outcomes.size(); ++i) {
    if (!outcomes[i].metrics.has_value() || outcomes[i].fitted == nullptr) continue;
    const CandidateMetrics& m = *outcomes[i].metrics;
    int& b = best[static_cast<int>(m.affordance)];
    if (b < 0 || rank(m) > rank(*outcomes[b].metrics)) b = static_cast<int>(i);
  }
  // The one-standard-error rule (Breiman): the computed evidence, which fits nothing, serves
  // when its balanced accuracy is within one standard error of the best learned candidate's;
  // with a handful of positive models per fold, a learned candidate's lead below that is
  // noise, and the evidence does not depend on which models were trained on.
  for (size_t i = 0; i < outcomes.size(); ++i) {
    if (!outcomes[i].metrics.has_value() || outcomes[i].fitted == nullptr) continue;
    const CandidateMetrics& m = *outcomes[i].metrics;
    int& b = best[static_cast<int>(m.affordance)];
    if (m.classifier != ClassifierKind::kComputed || b < 0 || m.params == "constant") continue;
    const CandidateMetrics& leader = *outcomes[b].metrics;
    if (m.cv_balanced_accuracy >= leader.cv_balanced_accuracy - BalancedStandardError(leader)) {
      b = static_cast<int>(i);
    }
  }
  for (int b : best) {
    if (b >= 0) outcomes[b].metrics->selected = true;
  }
  for (size_t i = 0; i < outcomes.size(); ++i) {
    if (!outcomes[i].metrics.has_value()) continue;
    result.candidates.push_back(*outcomes[i].metrics);
    if (options.keep_all_candidates) result.fitted.push_back(outcomes[i].fitted);
    if (outcomes[i].metrics->selected) {
      ClassifierSetBuilder::Put(result.classifiers, outcomes[i].fitted, *outcomes[i].metrics);
    }
  }
  if (progress) progress(1.0, "done");
  return result;
}

}  // namespace afford
