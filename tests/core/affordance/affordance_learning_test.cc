#include "core/affordance/affordance_learning.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/affordance/computed_evidence.h"
#include "core/geometry/surface_sampling.h"

namespace afford {
namespace {

constexpr int kDims = 135;  // NDS3

// Synthetic poses: rollable when features 0-9 are high, containment when 10-19 are; every
// other feature is noise. 24 models with 3 poses each.
std::vector<TrainingExample> SyntheticExamples(uint64_t seed, int models = 24) {
  SplitMix64 rng(seed);
  std::vector<TrainingExample> out;
  for (int m = 0; m < models; ++m) {
    for (int p = 0; p < 3; ++p) {
      TrainingExample e;
      e.group = m;
      std::vector<float> f(kDims);
      for (float& v : f) v = static_cast<float>(rng.Uniform());
      const bool rollable = (m + p) % 3 == 0;
      const bool containment = m % 2 == 0 && p == 0;
      // Like a histogram, the signal is spread over several bins.
      for (int j = 0; j < 10; ++j) {
        f[j] += rollable ? 1.0f : -1.0f;
        f[10 + j] += containment ? 1.0f : -1.0f;
      }
      e.features[static_cast<int>(PoseDescriptor::kNds3)] = f;
      e.target[static_cast<int>(Affordance::kRollable)] = rollable;
      e.target[static_cast<int>(Affordance::kContainment)] = containment;
      // Sittable: never in this set (one class only); unstable: uncertain (left out).
      e.target[static_cast<int>(Affordance::kSittable)] = false;
      out.push_back(e);
    }
  }
  return out;
}

TrainingOptions Nds3Only() {
  TrainingOptions o;
  o.descriptors = {PoseDescriptor::kNds3};
  return o;
}

TEST(AffordanceLearningTest, LearnsSeparableAffordancesAndPredictsHeldOutPoses) {
  const auto result = TrainClassifiers(SyntheticExamples(1), Nds3Only());
  ASSERT_TRUE(result.ok()) << result.status();
  // 2 learnable affordances x 1 descriptor x 3 classifiers, plus sittable (constant).
  EXPECT_EQ(result->candidates.size(), 9u);
  for (const CandidateMetrics& m : result->candidates) {
    if (m.affordance == Affordance::kSittable) {
      EXPECT_EQ(m.params, "constant");
      continue;
    }
    EXPECT_GE(m.cv_accuracy, 0.95)
        << AffordanceName(m.affordance) << " " << ClassifierKindName(m.classifier);
    EXPECT_EQ(m.examples, 72);
  }
  const ClassifierSet& set = result->classifiers;
  EXPECT_TRUE(set.Has(Affordance::kRollable));
  EXPECT_FALSE(set.Has(Affordance::kUnstable));  // no labelled example
  EXPECT_EQ(set.Selected().size(), 3u);
  EXPECT_THAT(set.RequiredDescriptors(), ::testing::ElementsAre(PoseDescriptor::kNds3));

  int correct = 0, total = 0;
  for (const TrainingExample& e : SyntheticExamples(99, 10)) {
    for (Affordance a : {Affordance::kRollable, Affordance::kContainment}) {
      auto p = set.PredictAvailable(a, e.features);
      ASSERT_TRUE(p.ok()) << p.status();
      EXPECT_GE(*p, 0.0);
      EXPECT_LE(*p, 1.0);
      correct += (*p >= 0.5) == *e.target[static_cast<int>(a)];
      ++total;
    }
  }
  EXPECT_EQ(correct, total);
  EXPECT_EQ(set.PredictAvailable(Affordance::kUnstable, SyntheticExamples(3, 1)[0].features)
                .status()
                .code(),
            absl::StatusCode::kNotFound);
}

TEST(AffordanceLearningTest, SerialisedSetPredictsTheSame) {
  const auto result = TrainClassifiers(SyntheticExamples(2), Nds3Only());
  ASSERT_TRUE(result.ok()) << result.status();
  auto text = result->classifiers.Serialize();
  ASSERT_TRUE(text.ok()) << text.status();
  auto loaded = ClassifierSet::Deserialize(*text);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ASSERT_EQ(loaded->Selected().size(), result->classifiers.Selected().size());
  for (const TrainingExample& e : SyntheticExamples(5, 4)) {
    for (Affordance a : {Affordance::kRollable, Affordance::kContainment, Affordance::kSittable}) {
      EXPECT_DOUBLE_EQ(*loaded->PredictAvailable(a, e.features),
                       *result->classifiers.PredictAvailable(a, e.features));
    }
  }
  EXPECT_EQ(ClassifierSet::Deserialize("not yaml at all {").status().code(),
            absl::StatusCode::kDataLoss);
}

TEST(AffordanceLearningTest, EveryClassifierKindSurvivesSerialisation) {
  for (ClassifierKind kind : kAllClassifierKinds) {
    TrainingOptions o = Nds3Only();
    o.classifiers = {kind};
    const auto result = TrainClassifiers(SyntheticExamples(4), o);
    ASSERT_TRUE(result.ok()) << result.status();
    auto loaded = ClassifierSet::Deserialize(*result->classifiers.Serialize());
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    const auto e = SyntheticExamples(8, 1)[0];
    EXPECT_DOUBLE_EQ(*loaded->PredictAvailable(Affordance::kRollable, e.features),
                     *result->classifiers.PredictAvailable(Affordance::kRollable, e.features))
        << ClassifierKindName(kind);
  }
}

TEST(AffordanceLearningTest, CancelStopsTraining) {
  std::atomic<bool> cancel{true};
  EXPECT_EQ(TrainClassifiers(SyntheticExamples(1), Nds3Only(), nullptr, &cancel).status().code(),
            absl::StatusCode::kCancelled);
}

TEST(AffordanceLearningTest, ReportsProgressUpToOne) {
  std::vector<double> seen;
  ASSERT_TRUE(TrainClassifiers(SyntheticExamples(1), Nds3Only(), [&](double f, const std::string&) {
                seen.push_back(f);
              }).ok());
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_DOUBLE_EQ(seen.back(), 1.0);
}

TEST(AffordanceLearningTest, RejectsBadInput) {
  TrainingOptions one_fold = Nds3Only();
  one_fold.folds = 1;
  EXPECT_EQ(TrainClassifiers(SyntheticExamples(1), one_fold).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(TrainClassifiers({}, Nds3Only()).status().code(), absl::StatusCode::kInvalidArgument);
  TrainingOptions see = Nds3Only();
  see.descriptors = {PoseDescriptor::kSee};  // not in the examples
  EXPECT_EQ(TrainClassifiers(SyntheticExamples(1), see).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

// Evidence descriptors whose measures are noise and whose posture says whether the pose is
// upright (cosine 1) or upside down (-1).
TrainingExample EvidenceExample(SplitMix64& rng, int64_t group, bool upright) {
  TrainingExample e;
  e.group = group;
  std::vector<float> f(kEvidenceFeatureCount);
  for (float& v : f) v = static_cast<float>(rng.Uniform());
  f[kEvidenceFeatureCount - kPostureFeatureCount] = upright ? 1.0f : -1.0f;
  e.features[static_cast<int>(PoseDescriptor::kEvidence)] = f;
  return e;
}

// Stacking onto is a use, which the posture tells; rolling is physics, which it must not.
TEST(AffordanceLearningTest, OnlyAffordancesOfUseReadThePosture) {
  SplitMix64 rng(5);
  std::vector<TrainingExample> examples;
  for (int m = 0; m < 24; ++m) {
    for (const bool upright : {true, false}) {
      TrainingExample e = EvidenceExample(rng, m, upright);
      e.target[static_cast<int>(Affordance::kRollable)] = upright;
      e.target[static_cast<int>(Affordance::kStackableOnto)] = upright;
      examples.push_back(e);
    }
  }
  TrainingOptions options;
  options.descriptors = {PoseDescriptor::kEvidence};
  options.classifiers = {ClassifierKind::kSvm};
  const auto result = TrainClassifiers(examples, options);
  ASSERT_TRUE(result.ok()) << result.status();
  const ClassifierSet& set = result->classifiers;
  for (int trial = 0; trial < 10; ++trial) {
    TrainingExample upright = EvidenceExample(rng, 100, true);
    TrainingExample upside_down = upright;
    upside_down.features[static_cast<int>(PoseDescriptor::kEvidence)]
                        [kEvidenceFeatureCount - kPostureFeatureCount] = -1.0f;
    auto stack_up = set.PredictAvailable(Affordance::kStackableOnto, upright.features);
    auto stack_down = set.PredictAvailable(Affordance::kStackableOnto, upside_down.features);
    auto roll_up = set.PredictAvailable(Affordance::kRollable, upright.features);
    auto roll_down = set.PredictAvailable(Affordance::kRollable, upside_down.features);
    ASSERT_TRUE(stack_up.ok() && stack_down.ok() && roll_up.ok() && roll_down.ok());
    EXPECT_GE(*stack_up, 0.5);
    EXPECT_LT(*stack_down, 0.5);
    EXPECT_EQ(*roll_up, *roll_down);
  }
}

TEST(AffordanceLearningTest, MissingDescriptorAtPredictionIsFailedPrecondition) {
  const auto result = TrainClassifiers(SyntheticExamples(1), Nds3Only());
  ASSERT_TRUE(result.ok());
  PoseFeatures empty;
  EXPECT_EQ(result->classifiers.PredictAvailable(Affordance::kRollable, empty).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace afford
