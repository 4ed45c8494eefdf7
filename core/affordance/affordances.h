#pragma once
// The six object-level ("0-order") affordances of paper 000, the operator's label rules on a
// stable pose's up vector (../shared/data/labels/affordances.json), and how per-pose labels,
// predictions and geometry combine into the state a client sees.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace afford {

enum class Affordance {
  kRollable = 0,
  kContainment,
  kLiquidContainment,
  kUnstable,
  kStackableOnto,
  kSittable,
};
inline constexpr int kAffordanceCount = 6;
inline constexpr std::array<Affordance, kAffordanceCount> kAllAffordances = {
    Affordance::kRollable, Affordance::kContainment,   Affordance::kLiquidContainment,
    Affordance::kUnstable, Affordance::kStackableOnto, Affordance::kSittable};

// The stable names scripts read: "rollable", "containment", "liquid-containment", "unstable",
// "stackable-onto", "sittable".
std::string AffordanceName(Affordance affordance);
// INVALID_ARGUMENT naming the accepted names for anything else.
absl::StatusOr<Affordance> ParseAffordance(std::string_view name);

// Geometric definition of unstable (affordances.json): the pose's minimum tipping angle
// atan(d / h) is below this.
inline constexpr double kUnstableTippingAngleDeg = 15.0;
bool ComputedUnstable(double tipping_angle_rad);

enum class LabelRule { kUpright, kUpsideDown, kSide, kAny, kNever, kUncertain, kComputed };
std::string LabelRuleName(LabelRule rule);
// INVALID_ARGUMENT naming the accepted rules. "computed" is accepted for unstable only.
absl::StatusOr<LabelRule> ParseLabelRule(std::string_view name, Affordance affordance);

// A rule set as the operator writes it: available in a pose where any rule holds.
struct RuleLabel {
  std::vector<LabelRule> rules;
  double tolerance_deg = 25.0;
  std::string up_axis;  // the model's canonical up the rules refer to; empty: the model's own
};

// The label of one affordance in one stable pose: available, not available, or no usable
// label (uncertain, or never labelled). Uncertain poses stay out of training and scoring.
enum class PoseLabel { kUnlabelled, kUncertain, kAvailable, kNotAvailable };

// Expands a rule set onto the stable poses. `up_in_model` holds each pose's up vector, the
// model frame; `canonical_up` is the unit up axis the rules refer to. kComputed leaves a pose
// unlabelled unless another rule of the set makes it available: geometry decides there
// (AffordanceEvidence::computed_available), and training uses the geometric answer.
std::vector<PoseLabel> ExpandRules(const RuleLabel& label,
                                   const std::vector<Eigen::Vector3d>& up_in_model,
                                   const Eigen::Vector3d& canonical_up);

// The training target of one affordance in one pose: the operator's label; for unstable
// without one, the geometric answer; nullopt (left out of training and scoring) otherwise,
// and always for an uncertain label.
std::optional<bool> TrainingTarget(Affordance affordance, PoseLabel label,
                                   double tipping_angle_rad);

enum class AffordanceState { kAvailable, kHidden, kAbsent };
enum class AffordanceSource { kLabel, kPredicted, kComputed };
std::string AffordanceStateName(AffordanceState state);     // available, hidden, absent
std::string AffordanceSourceName(AffordanceSource source);  // label, predicted, computed

// One affordance in one pose, as resolved for a client.
struct ResolvedAffordance {
  AffordanceState state = AffordanceState::kAbsent;
  AffordanceSource source = AffordanceSource::kPredicted;
  double confidence = 0;  // of `state`, in [0, 1]; 1 for operator labels and geometry
  // Every source's own answer where it has one (also where another decides `state`).
  std::optional<AffordanceState> computed_state;
  std::optional<double> computed_confidence;
  std::optional<AffordanceState> predicted_state;
  std::optional<double> predicted_confidence;
};

// Per pose evidence for one affordance of one model: operator labels (already expanded from
// rules), the classifier's probability that it is available in that pose, and the computed
// evidence's (computed_evidence.h; for unstable the tipping angle's 1 or 0). Any of the
// vectors may be empty (no such evidence); a non-empty one has one entry per pose.
struct AffordanceEvidence {
  std::vector<PoseLabel> labels;
  std::vector<double> predicted_probability;
  std::vector<double> computed_probability;
  // Which of the two decides where there is no label: geometry for unstable (its definition),
  // else the classifier where one is served and the computed evidence where none is (or where
  // training chose the evidence itself, which then serves as "computed").
  bool computed_first = false;
};

// Combines evidence into a state per pose. Precedence: an operator label for the pose, then
// computed and predicted in the order `computed_first` says; a pose with none of these is absent
// with confidence 0 unless another pose makes it hidden. Hidden: not available here but available
// in some other pose of the same model.
std::vector<ResolvedAffordance> ResolveAffordance(const AffordanceEvidence& evidence,
                                                  int pose_count);

}  // namespace afford
