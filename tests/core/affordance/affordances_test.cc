#include "core/affordance/affordances.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

namespace afford {
namespace {

using ::testing::ElementsAre;

TEST(AffordanceNamesTest, RoundTripAndRejectUnknown) {
  for (Affordance a : kAllAffordances) {
    auto parsed = ParseAffordance(AffordanceName(a));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, a);
  }
  EXPECT_EQ(AffordanceName(Affordance::kLiquidContainment), "liquid-containment");
  EXPECT_EQ(AffordanceName(Affordance::kStackableOnto), "stackable-onto");
  const auto bad = ParseAffordance("graspable");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), ::testing::HasSubstr("sittable"));
}

TEST(LabelRuleTest, ComputedOnlyForUnstable) {
  EXPECT_TRUE(ParseLabelRule("computed", Affordance::kUnstable).ok());
  EXPECT_EQ(ParseLabelRule("computed", Affordance::kSittable).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseLabelRule("sideways", Affordance::kRollable).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// Poses of a can with canonical up +Z: upright, upside down, on its side, and tilted 30 deg.
const std::vector<Eigen::Vector3d> kUps = {
    {0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {0, std::sin(M_PI / 6), std::cos(M_PI / 6)}};

TEST(ExpandRulesTest, RulesFollowTheLabelFile) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  RuleLabel upright{{LabelRule::kUpright}, 25.0, ""};
  EXPECT_THAT(ExpandRules(upright, kUps, up),
              ElementsAre(PoseLabel::kAvailable, PoseLabel::kNotAvailable, PoseLabel::kNotAvailable,
                          PoseLabel::kNotAvailable));
  upright.tolerance_deg = 31;
  EXPECT_EQ(ExpandRules(upright, kUps, up)[3], PoseLabel::kAvailable);
  RuleLabel side_or_down{{LabelRule::kSide, LabelRule::kUpsideDown}, 25.0, ""};
  EXPECT_THAT(ExpandRules(side_or_down, kUps, up),
              ElementsAre(PoseLabel::kNotAvailable, PoseLabel::kAvailable, PoseLabel::kAvailable,
                          PoseLabel::kNotAvailable));
  EXPECT_THAT(ExpandRules({{LabelRule::kAny}, 25.0, ""}, kUps, up),
              ::testing::Each(PoseLabel::kAvailable));
  EXPECT_THAT(ExpandRules({{LabelRule::kNever}, 25.0, ""}, kUps, up),
              ::testing::Each(PoseLabel::kNotAvailable));
  EXPECT_THAT(ExpandRules({{LabelRule::kUncertain}, 25.0, ""}, kUps, up),
              ::testing::Each(PoseLabel::kUncertain));
  EXPECT_THAT(ExpandRules({{LabelRule::kComputed}, 25.0, ""}, kUps, up),
              ::testing::Each(PoseLabel::kUnlabelled));
}

TEST(ResolveAffordanceTest, LabelsGiveAvailableHiddenAbsent) {
  AffordanceEvidence containment;
  containment.labels = {PoseLabel::kAvailable, PoseLabel::kNotAvailable};
  const auto r = ResolveAffordance(containment, 2);
  EXPECT_EQ(r[0].state, AffordanceState::kAvailable);
  EXPECT_EQ(r[1].state, AffordanceState::kHidden);
  EXPECT_EQ(r[0].source, AffordanceSource::kLabel);
  EXPECT_DOUBLE_EQ(r[1].confidence, 1.0);

  AffordanceEvidence never;
  never.labels = {PoseLabel::kNotAvailable, PoseLabel::kNotAvailable};
  for (const auto& x : ResolveAffordance(never, 2)) {
    EXPECT_EQ(x.state, AffordanceState::kAbsent);
    EXPECT_DOUBLE_EQ(x.confidence, 1.0);
  }
}

TEST(ResolveAffordanceTest, PredictionsFillUnlabelledPosesWithConfidence) {
  AffordanceEvidence e;
  e.labels = {PoseLabel::kUncertain, PoseLabel::kUncertain, PoseLabel::kUncertain};
  e.predicted_probability = {0.9, 0.2, 0.4};
  const auto r = ResolveAffordance(e, 3);
  EXPECT_EQ(r[0].state, AffordanceState::kAvailable);
  EXPECT_EQ(r[0].source, AffordanceSource::kPredicted);
  EXPECT_DOUBLE_EQ(r[0].confidence, 0.9);
  EXPECT_EQ(r[1].state, AffordanceState::kHidden);
  EXPECT_DOUBLE_EQ(r[1].confidence, 0.8 * 0.9);

  e.predicted_probability = {0.1, 0.3, 0.4};
  const auto absent = ResolveAffordance(e, 3);
  EXPECT_EQ(absent[2].state, AffordanceState::kAbsent);
  EXPECT_DOUBLE_EQ(absent[2].confidence, 0.6);  // the least sure "not available" pose
}

TEST(ResolveAffordanceTest, UnstableReportsGeometryAndPrediction) {
  AffordanceEvidence e;
  e.computed_probability = {0, 1};
  e.computed_first = true;
  e.predicted_probability = {0.7, 0.8};
  const auto r = ResolveAffordance(e, 2);
  EXPECT_EQ(r[0].state, AffordanceState::kHidden);
  EXPECT_EQ(r[0].source, AffordanceSource::kComputed);
  ASSERT_TRUE(r[0].predicted_state.has_value());
  EXPECT_EQ(*r[0].predicted_state, AffordanceState::kAvailable);
  EXPECT_EQ(*r[1].computed_state, AffordanceState::kAvailable);
  // An operator label still wins over geometry.
  e.labels = {PoseLabel::kAvailable, PoseLabel::kUnlabelled};
  EXPECT_EQ(ResolveAffordance(e, 2)[0].source, AffordanceSource::kLabel);
}

TEST(ResolveAffordanceTest, AServedClassifierDecidesBeforeTheComputedEvidenceWhichFillsIn) {
  AffordanceEvidence e;
  e.computed_probability = {0.9, 0.2};
  e.predicted_probability = {0.3, 0.6};
  auto r = ResolveAffordance(e, 2);
  EXPECT_EQ(r[0].source, AffordanceSource::kPredicted);
  EXPECT_EQ(r[0].state, AffordanceState::kHidden);
  EXPECT_EQ(*r[0].computed_state, AffordanceState::kAvailable);
  EXPECT_DOUBLE_EQ(*r[0].computed_confidence, 0.9);
  // No classifier served: the computed evidence decides, with its own confidence.
  e.predicted_probability.clear();
  r = ResolveAffordance(e, 2);
  EXPECT_EQ(r[0].source, AffordanceSource::kComputed);
  EXPECT_EQ(r[0].state, AffordanceState::kAvailable);
  EXPECT_DOUBLE_EQ(r[0].confidence, 0.9);
  EXPECT_EQ(r[1].state, AffordanceState::kHidden);
  EXPECT_DOUBLE_EQ(r[1].confidence, 0.8 * 0.9);
  EXPECT_FALSE(r[1].predicted_state.has_value());
}

TEST(ResolveAffordanceTest, NoEvidenceIsAbsentWithZeroConfidence) {
  const auto r = ResolveAffordance({}, 2);
  EXPECT_EQ(r[0].state, AffordanceState::kAbsent);
  EXPECT_DOUBLE_EQ(r[0].confidence, 0.0);
}

TEST(ComputedUnstableTest, FifteenDegreeThreshold) {
  EXPECT_TRUE(ComputedUnstable(14.9 * M_PI / 180));
  EXPECT_FALSE(ComputedUnstable(15.1 * M_PI / 180));
}

}  // namespace
}  // namespace afford
