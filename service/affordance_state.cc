#include "service/affordance_state.h"

#include <cmath>

#include "core/affordance/computed_evidence.h"
#include "core/stable_poses/model_analysis.h"

namespace afford {

char PoseLabelChar(PoseLabel label) {
  switch (label) {
    case PoseLabel::kAvailable:
      return '1';
    case PoseLabel::kNotAvailable:
      return '0';
    case PoseLabel::kUncertain:
      return '?';
    case PoseLabel::kUnlabelled:
      return '.';
  }
  return '.';
}

PoseLabel PoseLabelFromChar(char c) {
  switch (c) {
    case '1':
      return PoseLabel::kAvailable;
    case '0':
      return PoseLabel::kNotAvailable;
    case '?':
      return PoseLabel::kUncertain;
    default:
      return PoseLabel::kUnlabelled;
  }
}

PoseLabelsByAffordance ExpandModelLabels(const storage::ModelRecord& model) {
  PoseLabelsByAffordance out;
  std::vector<Eigen::Vector3d> ups;
  for (const auto& p : model.stable_poses) ups.push_back(p.up);
  for (const storage::AffordanceLabelRecord& label : model.labels) {
    const absl::StatusOr<Affordance> affordance = ParseAffordance(label.affordance);
    if (!affordance.ok()) continue;  // written by a newer build; ignore
    std::vector<PoseLabel>& poses = out[static_cast<int>(*affordance)];
    if (!label.rules.empty()) {
      RuleLabel rule;
      rule.tolerance_deg = label.tolerance_deg;
      for (const std::string& name : label.rules) {
        const absl::StatusOr<LabelRule> r = ParseLabelRule(name, *affordance);
        if (r.ok()) rule.rules.push_back(*r);
      }
      const absl::StatusOr<Eigen::Vector3d> up =
          ParseUpAxis(label.up_axis.empty() ? model.up_axis : label.up_axis);
      poses = ExpandRules(rule, ups, up.ok() ? *up : Eigen::Vector3d::UnitZ());
    } else {
      poses.assign(ups.size(), PoseLabel::kUnlabelled);
      for (size_t i = 0; i < label.per_pose.size() && i < poses.size(); ++i) {
        poses[i] = PoseLabelFromChar(label.per_pose[i]);
      }
    }
  }
  return out;
}

bool HasLabels(const storage::ModelRecord& model) { return !model.labels.empty(); }

std::vector<PoseAffordances> ResolveModelAffordances(const storage::ModelRecord& model) {
  const int poses = static_cast<int>(model.stable_poses.size());
  const PoseLabelsByAffordance labels = ExpandModelLabels(model);
  std::vector<PoseAffordances> out(poses);
  // The computed evidence of every pose, or none for a model stored before it existed.
  std::vector<PoseEvidence> measured;
  for (const auto& p : model.stable_poses) {
    const std::optional<PoseEvidence> e = UnpackPoseEvidence(p.evidence);
    if (!e.has_value()) {
      measured.clear();
      break;
    }
    measured.push_back(*e);
  }
  for (Affordance a : kAllAffordances) {
    const int ai = static_cast<int>(a);
    AffordanceEvidence evidence;
    evidence.labels = labels[ai];
    if (model.prediction.has_value() && model.prediction->available_probability.size() ==
                                            static_cast<size_t>(poses) * kAffordanceCount) {
      evidence.predicted_probability.resize(poses);
      bool any = false;
      for (int i = 0; i < poses; ++i) {
        const double p = model.prediction->available_probability[i * kAffordanceCount + ai];
        evidence.predicted_probability[i] = p;
        any |= !std::isnan(p);
      }
      if (!any) evidence.predicted_probability.clear();  // no classifier for this affordance
    }
    if (a == Affordance::kUnstable) {
      // Its definition: geometry first.
      evidence.computed_first = true;
      for (const auto& p : model.stable_poses) {
        evidence.computed_probability.push_back(ComputedUnstable(p.tipping_angle_rad) ? 1 : 0);
      }
    } else {
      for (const PoseEvidence& e : measured) {
        evidence.computed_probability.push_back(e.available_probability[ai]);
      }
    }
    const std::vector<ResolvedAffordance> resolved = ResolveAffordance(evidence, poses);
    for (int i = 0; i < poses; ++i) out[i][ai] = resolved[i];
  }
  return out;
}

}  // namespace afford
