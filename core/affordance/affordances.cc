#include "core/affordance/affordances.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace afford {
namespace {

constexpr std::array<const char*, kAffordanceCount> kAffordanceNames = {
    "rollable", "containment", "liquid-containment", "unstable", "stackable-onto", "sittable"};

constexpr std::array<const char*, 7> kRuleNames = {"upright", "upside_down", "side",    "any",
                                                   "never",   "uncertain",   "computed"};

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

// The state implied by availability probabilities alone (nullopt entries: no evidence).
struct PoseBelief {
  bool known = false;
  double p_available = 0;
  AffordanceSource source = AffordanceSource::kPredicted;
};

// What every pose's state needs from the other poses, gathered in one pass: the two largest
// availabilities (the best "other" pose of any pose is one of them) and the least sure
// "not available".
struct BeliefSummary {
  double best = 0, second = 0;
  int best_pose = -1;
  double min_not_available = 1;
  bool any_known = false;
};

BeliefSummary Summarise(const std::vector<PoseBelief>& beliefs) {
  BeliefSummary s;
  for (size_t j = 0; j < beliefs.size(); ++j) {
    if (!beliefs[j].known) continue;
    s.any_known = true;
    const double p = beliefs[j].p_available;
    s.min_not_available = std::min(s.min_not_available, 1 - p);
    if (s.best_pose < 0 || p > s.best) {
      s.second = s.best_pose < 0 ? 0 : s.best;
      s.best = p;
      s.best_pose = static_cast<int>(j);
    } else {
      s.second = std::max(s.second, p);
    }
  }
  return s;
}

void StateFromBeliefs(const std::vector<PoseBelief>& beliefs, const BeliefSummary& summary,
                      int pose, AffordanceState* state, double* confidence) {
  const double best_other = summary.best_pose == pose ? summary.second : summary.best;
  const PoseBelief& here = beliefs[pose];
  if (here.known && here.p_available >= 0.5) {
    *state = AffordanceState::kAvailable;
    *confidence = here.p_available;
  } else if (best_other >= 0.5) {
    *state = AffordanceState::kHidden;
    *confidence = here.known ? (1 - here.p_available) * best_other : 0;
  } else {
    *state = AffordanceState::kAbsent;
    *confidence = summary.any_known && here.known ? summary.min_not_available : 0;
  }
}

}  // namespace

std::string AffordanceName(Affordance affordance) {
  return kAffordanceNames[static_cast<int>(affordance)];
}

absl::StatusOr<Affordance> ParseAffordance(std::string_view name) {
  for (int i = 0; i < kAffordanceCount; ++i) {
    if (name == kAffordanceNames[i]) return static_cast<Affordance>(i);
  }
  return absl::InvalidArgumentError(absl::StrCat("unknown affordance '", std::string(name),
                                                 "'; expected one of ",
                                                 absl::StrJoin(kAffordanceNames, ", ")));
}

bool ComputedUnstable(double tipping_angle_rad) {
  return tipping_angle_rad * 180.0 / M_PI < kUnstableTippingAngleDeg;
}

std::string LabelRuleName(LabelRule rule) { return kRuleNames[static_cast<int>(rule)]; }

absl::StatusOr<LabelRule> ParseLabelRule(std::string_view name, Affordance affordance) {
  for (size_t i = 0; i < kRuleNames.size(); ++i) {
    if (name != kRuleNames[i]) continue;
    const auto rule = static_cast<LabelRule>(i);
    if (rule == LabelRule::kComputed && affordance != Affordance::kUnstable) {
      return absl::InvalidArgumentError(absl::StrCat(
          "rule 'computed' is defined for unstable only, not for ", AffordanceName(affordance)));
    }
    return rule;
  }
  return absl::InvalidArgumentError(absl::StrCat("unknown label rule '", std::string(name),
                                                 "'; expected one of ",
                                                 absl::StrJoin(kRuleNames, ", ")));
}

std::vector<PoseLabel> ExpandRules(const RuleLabel& label,
                                   const std::vector<Eigen::Vector3d>& up_in_model,
                                   const Eigen::Vector3d& canonical_up) {
  std::vector<PoseLabel> out(up_in_model.size(), PoseLabel::kNotAvailable);
  const bool uncertain =
      std::count(label.rules.begin(), label.rules.end(), LabelRule::kUncertain) > 0;
  const bool computed =
      std::count(label.rules.begin(), label.rules.end(), LabelRule::kComputed) > 0;
  for (size_t i = 0; i < up_in_model.size(); ++i) {
    if (uncertain) {
      out[i] = PoseLabel::kUncertain;
      continue;
    }
    const double angle = AngleDeg(up_in_model[i], canonical_up);
    bool available = false;
    for (LabelRule rule : label.rules) {
      switch (rule) {
        case LabelRule::kUpright:
          available |= angle <= label.tolerance_deg;
          break;
        case LabelRule::kUpsideDown:
          available |= 180.0 - angle <= label.tolerance_deg;
          break;
        case LabelRule::kSide:
          available |= std::abs(angle - 90.0) <= label.tolerance_deg;
          break;
        case LabelRule::kAny:
          available = true;
          break;
        case LabelRule::kNever:
          break;
        case LabelRule::kUncertain:
          break;
        case LabelRule::kComputed:
          break;
      }
    }
    // "computed" hands the pose to geometry: no operator label (source "computed").
    out[i] = available ? PoseLabel::kAvailable
                       : (computed ? PoseLabel::kUnlabelled : PoseLabel::kNotAvailable);
  }
  return out;
}

std::optional<bool> TrainingTarget(Affordance affordance, PoseLabel label,
                                   double tipping_angle_rad) {
  switch (label) {
    case PoseLabel::kAvailable:
      return true;
    case PoseLabel::kNotAvailable:
      return false;
    case PoseLabel::kUncertain:
      return std::nullopt;
    case PoseLabel::kUnlabelled:
      break;
  }
  if (affordance == Affordance::kUnstable) return ComputedUnstable(tipping_angle_rad);
  return std::nullopt;
}

std::string AffordanceStateName(AffordanceState state) {
  switch (state) {
    case AffordanceState::kAvailable:
      return "available";
    case AffordanceState::kHidden:
      return "hidden";
    case AffordanceState::kAbsent:
      return "absent";
  }
  return "absent";
}

std::string AffordanceSourceName(AffordanceSource source) {
  switch (source) {
    case AffordanceSource::kLabel:
      return "label";
    case AffordanceSource::kPredicted:
      return "predicted";
    case AffordanceSource::kComputed:
      return "computed";
  }
  return "predicted";
}

std::vector<ResolvedAffordance> ResolveAffordance(const AffordanceEvidence& evidence,
                                                  int pose_count) {
  std::vector<PoseBelief> combined(pose_count), computed(pose_count), predicted(pose_count);
  for (int i = 0; i < pose_count; ++i) {
    if (!evidence.computed_probability.empty()) {
      computed[i] = {true, evidence.computed_probability[i], AffordanceSource::kComputed};
    }
    if (!evidence.predicted_probability.empty()) {
      predicted[i] = {true, evidence.predicted_probability[i], AffordanceSource::kPredicted};
    }
    const PoseLabel label = evidence.labels.empty() ? PoseLabel::kUnlabelled : evidence.labels[i];
    if (label == PoseLabel::kAvailable || label == PoseLabel::kNotAvailable) {
      combined[i] = {true, label == PoseLabel::kAvailable ? 1.0 : 0.0, AffordanceSource::kLabel};
    } else {
      const PoseBelief& first = evidence.computed_first ? computed[i] : predicted[i];
      combined[i] = first.known ? first : (evidence.computed_first ? predicted[i] : computed[i]);
    }
  }
  const BeliefSummary combined_summary = Summarise(combined);
  const BeliefSummary computed_summary = Summarise(computed);
  const BeliefSummary predicted_summary = Summarise(predicted);
  std::vector<ResolvedAffordance> out(pose_count);
  for (int i = 0; i < pose_count; ++i) {
    ResolvedAffordance& r = out[i];
    StateFromBeliefs(combined, combined_summary, i, &r.state, &r.confidence);
    r.source = combined[i].known ? combined[i].source : AffordanceSource::kPredicted;
    if (computed[i].known) {
      AffordanceState s;
      double c;
      StateFromBeliefs(computed, computed_summary, i, &s, &c);
      r.computed_state = s;
      r.computed_confidence = c;
    }
    if (predicted[i].known) {
      AffordanceState s;
      double c;
      StateFromBeliefs(predicted, predicted_summary, i, &s, &c);
      r.predicted_state = s;
      r.predicted_confidence = c;
    }
  }
  return out;
}

}  // namespace afford
