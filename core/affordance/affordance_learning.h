#pragma once
// Learning the 0-order affordances of paper 000 (section III-D): one binary classifier per
// affordance over one pose descriptor, SVM, Boosting or Random Forests (OpenCV ml), parameters
// by k-fold cross-validation grouped by model (a model's poses never straddle a fold), class
// imbalance weighted, and the best descriptor/classifier pair per affordance picked by
// validation accuracy. Beyond the paper: a "combined" descriptor (all requested descriptors,
// each standardised and weighted to equal share) competes with the single ones.
//
// Thread-safety: a trained ClassifierSet is immutable; Predict may be called from any number
// of threads.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/affordance/affordances.h"
#include "core/affordance/pose_descriptors.h"

namespace afford {

// The learnable kinds, and kComputed: no fitting, the computed evidence's probability itself
// (computed_evidence.h). It competes with the others for every affordance whenever the
// evidence descriptor is among the training descriptors, judged by the same cross-validation.
enum class ClassifierKind { kSvm = 0, kBoost, kRandomForest, kComputed };
inline constexpr std::array<ClassifierKind, 3> kAllClassifierKinds = {
    ClassifierKind::kSvm, ClassifierKind::kBoost, ClassifierKind::kRandomForest};
std::string ClassifierKindName(ClassifierKind kind);  // "svm", "boost", "rf", "computed"
// The learnable kinds only: "computed" is not a classifier one asks for.
absl::StatusOr<ClassifierKind> ParseClassifierKind(std::string_view name);

// The descriptor a classifier reads: one of the pose descriptors, or all requested ones
// combined. Named "see" .. "pfh" or "combined".
struct FeatureSpec {
  bool combined = false;
  PoseDescriptor descriptor = PoseDescriptor::kSee;  // when !combined
  std::string Name() const;
};

// Descriptors of one stable pose, indexed by PoseDescriptor; an entry may be empty when it
// was not computed (a classifier that needs it then fails with FAILED_PRECONDITION).
using PoseFeatures = std::array<std::vector<float>, kPoseDescriptorCount>;

// One stable pose of one model, with its targets.
struct TrainingExample {
  // Folds never split a group. The service groups by category (by model where there is
  // none), so the served choice is the one that held for categories it did not see.
  int64_t group = 0;
  PoseFeatures features;
  // Per affordance: 1 available, 0 not, nullopt left out (uncertain or unlabelled).
  std::array<std::optional<bool>, kAffordanceCount> target;
};

struct TrainingOptions {
  int folds = 2;  // the paper's k
  uint64_t seed = 1;
  std::vector<PoseDescriptor> descriptors = {kAllPoseDescriptors.begin(),
                                             kAllPoseDescriptors.end()};
  std::vector<ClassifierKind> classifiers = {kAllClassifierKinds.begin(),
                                             kAllClassifierKinds.end()};
  bool combined_descriptor = true;
  // Keep the fitted model of every candidate, not just the selected ones (for evaluation).
  bool keep_all_candidates = false;
  // Candidates (affordance x descriptor x classifier) train in parallel on this many threads.
  int threads = 2;
};

// Which stable poses of a model train: the most probable ones until they cover `coverage` of
// the drop probability, at most `max_poses`, at least one. A round object has dozens of
// near-identical rolling poses (one per facet of its side) and a ball hundreds; without the
// cap they would outweigh every other model.
struct PoseSelection {
  double coverage = 0.95;
  int max_poses = 12;
};
// Indices (ascending) into `probabilities`.
std::vector<int> SelectTrainingPoses(const std::vector<double>& probabilities,
                                     const PoseSelection& selection = {});

// Cross-validation result of one affordance x descriptor x classifier candidate.
struct CandidateMetrics {
  Affordance affordance = Affordance::kRollable;
  std::string descriptor;  // FeatureSpec::Name()
  ClassifierKind classifier = ClassifierKind::kSvm;
  std::string params;  // the chosen grid point, e.g. "C=10 gamma=0.0031"
  double cv_accuracy = 0;
  double cv_balanced_accuracy = 0;
  int examples = 0;
  int positives = 0;
  bool selected = false;  // the pair serving this affordance
};

class AffordanceClassifier;  // one fitted binary classifier (defined in the .cc)

class ClassifierSet {
 public:
  ClassifierSet();
  ~ClassifierSet();
  ClassifierSet(ClassifierSet&&) noexcept;
  ClassifierSet& operator=(ClassifierSet&&) noexcept;

  // The probability that `affordance` is available in the pose described by `features`.
  // NOT_FOUND when the set has no classifier for it (never trained: no labelled examples);
  // FAILED_PRECONDITION when a descriptor it reads is missing.
  absl::StatusOr<double> PredictAvailable(Affordance affordance,
                                          const PoseFeatures& features) const;
  bool Has(Affordance affordance) const;
  // The pose descriptors the selected classifiers read.
  std::vector<PoseDescriptor> RequiredDescriptors() const;
  // What serves each affordance (selected candidates only).
  const std::vector<CandidateMetrics>& Selected() const { return selected_; }

  // A self-contained text form (OpenCV FileStorage YAML) and back; DATA_LOSS for a damaged one.
  absl::StatusOr<std::string> Serialize() const;
  static absl::StatusOr<ClassifierSet> Deserialize(const std::string& text);

 private:
  friend struct ClassifierSetBuilder;
  std::array<std::shared_ptr<const AffordanceClassifier>, kAffordanceCount> classifiers_;
  std::vector<CandidateMetrics> selected_;
};

struct TrainingResult {
  ClassifierSet classifiers;
  std::vector<CandidateMetrics> candidates;  // every candidate, in evaluation order
  // With keep_all_candidates: the fitted candidate i predicts candidates[i]'s affordance
  // (null where fitting failed; the candidate's params say why).
  std::vector<std::shared_ptr<const AffordanceClassifier>> fitted;
};

// The probability of "available" from a fitted candidate (see TrainingResult::fitted).
absl::StatusOr<double> PredictWith(const AffordanceClassifier& classifier,
                                   const PoseFeatures& features);

// progress(fraction in [0, 1], what was just done), called from the worker threads one at a
// time. Checks `cancel` between candidates:
// CANCELLED when it was set. INVALID_ARGUMENT for no examples, bad folds, or missing
// descriptors; an affordance without both classes among its targets gets a constant
// classifier (reported with params "constant").
using TrainingProgress = std::function<void(double fraction, const std::string& stage)>;
absl::StatusOr<TrainingResult> TrainClassifiers(const std::vector<TrainingExample>& examples,
                                                const TrainingOptions& options,
                                                const TrainingProgress& progress = nullptr,
                                                const std::atomic<bool>* cancel = nullptr);

}  // namespace afford
