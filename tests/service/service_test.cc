#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "server/config.h"
#include "service/affordance_learner.h"
#include "service/model_records.h"
#include "service/registration.h"
#include "service/view_catalog.h"
#include "storage/model_store.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/time_scale.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;

TEST(RegistrationTest, ABrokenMeshLeavesTheStoreAsItWas) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  RegistrationRequest good{"cube", "box", "ply",
                           WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.1, 0.1}))};
  ASSERT_THAT(RegisterModel(**store, good), IsOk());
  RegistrationRequest broken{"flat", "", "obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"};
  EXPECT_THAT(RegisterModel(**store, broken), StatusIs(absl::StatusCode::kInvalidArgument));
  RegistrationRequest bad_name{"a/b", "", "ply", good.mesh_bytes};
  EXPECT_THAT(RegisterModel(**store, bad_name),
              StatusIs(absl::StatusCode::kInvalidArgument, "'/'"));
  EXPECT_EQ(*(*store)->CountModels(), 1);
}

TEST(RegistrationTest, ReplaceSwapsTheMeshOfANamedModel) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  RegistrationRequest first{"thing", "", "ply",
                            WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.1, 0.1}))};
  ASSERT_THAT(RegisterModel(**store, first), IsOk());
  RegistrationRequest second{"thing", "", "ply", WritePlyBinary(MakeRegularTetrahedron(0.1))};
  EXPECT_THAT(RegisterModel(**store, second), StatusIs(absl::StatusCode::kAlreadyExists));
  second.replace = true;
  auto replaced = RegisterModel(**store, second);
  ASSERT_THAT(replaced, IsOk());
  EXPECT_TRUE(replaced->replaced);
  EXPECT_EQ(replaced->model.stable_poses.size(), 4u);
}

TEST(RegistrationTest, ModelsStoredWithoutEvidenceGetItFilledIn) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  RegistrationRequest cube{"cube", "box", "ply",
                           WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.1, 0.1}))};
  auto added = RegisterModel(**store, cube);
  ASSERT_THAT(added, IsOk());
  const storage::ModelRecord& model = added->model;
  ASSERT_EQ(model.stable_poses.size(), 6u);
  for (const auto& p : model.stable_poses) EXPECT_TRUE(UnpackPoseEvidence(p.evidence).has_value());
  // As a database written before evidence existed: empty evidence on every pose.
  const std::vector<std::vector<double>> none(model.stable_poses.size());
  ASSERT_THAT((*store)->PutPoseEvidence(model.id, model.mesh_sha256, none), IsOk());
  EXPECT_FALSE(UnpackPoseEvidence((*store)->GetModel("cube", false)->stable_poses[0].evidence));
  EXPECT_THAT((*store)->PutPoseEvidence(model.id, "another mesh", none),
              StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT((*store)->PutPoseEvidence(model.id + 100, model.mesh_sha256, none),
              StatusIs(absl::StatusCode::kNotFound));

  const std::atomic<bool> stop{false};
  auto count = FillMissingEvidence(**store, {}, stop);
  ASSERT_THAT(count, IsOk());
  EXPECT_EQ(*count, 1);
  const auto filled = (*store)->GetModel("cube", false);
  ASSERT_THAT(filled, IsOk());
  for (const auto& p : filled->stable_poses) {
    const auto evidence = UnpackPoseEvidence(p.evidence);
    ASSERT_TRUE(evidence.has_value());
    // A closed box carries a load in every pose (a 10 cm face) and holds nothing.
    EXPECT_GT(evidence->available_probability[static_cast<int>(Affordance::kStackableOnto)], 0.99);
    EXPECT_EQ(evidence->liquid_volume_m3, 0);
  }
  count = FillMissingEvidence(**store, {}, stop);
  ASSERT_THAT(count, IsOk());
  EXPECT_EQ(*count, 0);  // nothing left to fill
  // Other settings: every model is measured again, with them.
  EvidenceOptions coarse;
  coarse.voxels_along_longest = 16;
  count = FillMissingEvidence(**store, coarse, stop);
  ASSERT_THAT(count, IsOk());
  EXPECT_EQ(*count, 1);
  const auto again =
      UnpackPoseEvidence((*store)->GetModel("cube", false)->stable_poses[0].evidence);
  ASSERT_TRUE(again.has_value());
  EXPECT_NEAR(again->voxel_m, 0.1 / 16, 1e-9);
  count = FillMissingEvidence(**store, coarse, stop);
  ASSERT_THAT(count, IsOk());
  EXPECT_EQ(*count, 0);
}

TEST(RegistrationTest, DemoModelsAreSeededOnce) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  auto first = SeedDemoModels(**store);
  ASSERT_THAT(first, IsOk());
  EXPECT_EQ(*first, 13);
  ASSERT_THAT((*store)->DeleteModel("mug"), IsOk());
  EXPECT_EQ(*SeedDemoModels(**store), 0);
  EXPECT_EQ(*(*store)->CountModels(), 12);
}

TEST(ViewCatalogTest, RenderingStopsForAModelDeletedMeanwhile) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  // A fine sphere: its 162 views take seconds, long enough to be caught in the making.
  RegistrationRequest ball{"ball", "", "ply", WritePlyBinary(MakeIcosphere(0.1, 5))};
  ASSERT_THAT(RegisterModel(**store, ball), IsOk());
  ViewOptions options;
  options.threads = 1;
  ViewCatalog catalog(store->get(), options);
  ASSERT_THAT(catalog.Start(), IsOk());
  const auto give_up = testing::DeadlineIn(std::chrono::seconds(10));
  while (catalog.BeingMade() != "ball" && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(catalog.BeingMade(), std::optional<std::string>("ball"));
  ASSERT_THAT((*store)->DeleteModel("ball"), IsOk());
  catalog.ModelChanged("ball");
  ASSERT_TRUE(catalog.WaitIdle(testing::Scaled(std::chrono::seconds(60))));
  EXPECT_EQ(catalog.Abandoned(), 1);
  EXPECT_TRUE(catalog.Ready().empty());
  EXPECT_EQ(catalog.StateOf("ball"), "pending");  // not ready, not failed: gone
}

TEST(DescriptorCacheKeyTest, ChangesWithMeshPoseScaleAndParameters) {
  storage::ModelRecord model;
  model.mesh_sha256 = "abc";
  model.scale_to_m = 1.0;
  model.stable_poses.resize(2);
  model.stable_poses[1].table_from_model(0, 3) = 0.1;
  const PoseDescriptorOptions options;
  const std::string key = DescriptorCacheKey(model, 0, PoseDescriptor::kNds3, options);
  EXPECT_EQ(key, DescriptorCacheKey(model, 0, PoseDescriptor::kNds3, options));
  EXPECT_NE(key, DescriptorCacheKey(model, 1, PoseDescriptor::kNds3, options));
  EXPECT_NE(key, DescriptorCacheKey(model, 0, PoseDescriptor::kNds5, options));
  PoseDescriptorOptions fewer = options;
  fewer.sample_count = 1000;
  EXPECT_NE(key, DescriptorCacheKey(model, 0, PoseDescriptor::kNds3, fewer));
  storage::ModelRecord scaled = model;
  scaled.scale_to_m = 0.01;
  EXPECT_NE(key, DescriptorCacheKey(scaled, 0, PoseDescriptor::kNds3, options));
  storage::ModelRecord other = model;
  other.mesh_sha256 = "abd";
  EXPECT_NE(key, DescriptorCacheKey(other, 0, PoseDescriptor::kNds3, options));
}

// Labels, one retrain, and what it leaves in the database: a serving version, cached
// descriptors under the current parameters only, and predictions for a model added later.
TEST(AffordanceLearnerTest, RetrainCachesDescriptorsServesAndPredictsNewModels) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  ASSERT_THAT(SeedDemoModels(**store), IsOk());
  AffordanceLearner learner(store->get());
  ASSERT_THAT(learner.Start(), IsOk());
  EXPECT_EQ(learner.Serving(), nullptr);
  LabelChange containment;
  containment.affordance = Affordance::kContainment;
  containment.rules = {"upright"};
  LabelChange sittable;
  sittable.affordance = Affordance::kSittable;
  sittable.rules = {"never"};
  for (const char* name : {"mug", "bowl", "box", "chair"}) {
    if (std::string(name) == "box" || std::string(name) == "chair") containment.rules = {"never"};
    ASSERT_THAT(learner.Label(name, {containment, sittable}), IsOk());
  }
  RetrainOptions options;
  options.training.descriptors = {PoseDescriptor::kNds3};
  options.training.classifiers = {ClassifierKind::kSvm};
  auto job = learner.StartRetrain(options);
  ASSERT_THAT(job, IsOk());
  EXPECT_EQ(job->state, "queued");
  learner.WaitIdle();
  auto done = (*store)->GetJob(job->id);
  ASSERT_THAT(done, IsOk());
  EXPECT_EQ(done->state, "succeeded") << done->message;
  ASSERT_NE(learner.Serving(), nullptr);
  EXPECT_EQ(learner.Serving()->version, 1);
  EXPECT_TRUE(learner.Serving()->classifiers.Has(Affordance::kContainment));
  EXPECT_FALSE(learner.Serving()->classifiers.Has(Affordance::kRollable));  // never labelled

  const storage::ModelRecord mug = *(*store)->GetModel("mug", false);
  ASSERT_TRUE(mug.prediction.has_value());
  EXPECT_EQ(mug.prediction->available_probability.size(), mug.stable_poses.size() * 6);
  EXPECT_THAT((*store)->GetCachedDescriptor(DescriptorCacheKey(mug, 0, PoseDescriptor::kNds3, {})),
              IsOk());
  PoseDescriptorOptions changed;
  changed.seed = 99;
  EXPECT_THAT(
      (*store)->GetCachedDescriptor(DescriptorCacheKey(mug, 0, PoseDescriptor::kNds3, changed)),
      StatusIs(absl::StatusCode::kNotFound));

  // Registered after training: predicted on arrival, with its descriptors cached.
  RegistrationRequest cup{"cup", "cup", "ply", WritePlyBinary(MakeCylinder(0.04, 0.1, 32))};
  auto added = RegisterModel(**store, cup, {}, &learner);
  ASSERT_THAT(added, IsOk());
  ASSERT_TRUE(added->model.prediction.has_value());
  EXPECT_EQ(added->model.prediction->classifier_version, 1);
  EXPECT_THAT(
      (*store)->GetCachedDescriptor(DescriptorCacheKey(added->model, 0, PoseDescriptor::kNds3, {})),
      IsOk());
}

// A database whose serving classifiers read an earlier version's evidence descriptor (14
// values, before the posture): a model added after the upgrade is registered, with its labels
// and computed evidence, and no learned prediction until the next retraining.
TEST(AffordanceLearnerTest, ClassifiersOfAnEarlierDescriptorDoNotStopRegistration) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  std::vector<TrainingExample> examples;
  for (int m = 0; m < 8; ++m) {
    for (int p = 0; p < 2; ++p) {
      TrainingExample e;
      e.group = m;
      std::vector<float> f(14, 0.1f * m);
      f[0] = p == 0 ? 1.0f : 0.0f;
      e.features[static_cast<int>(PoseDescriptor::kEvidence)] = f;
      e.target[static_cast<int>(Affordance::kContainment)] = p == 0;
      examples.push_back(e);
    }
  }
  TrainingOptions training;
  training.descriptors = {PoseDescriptor::kEvidence};
  training.classifiers = {ClassifierKind::kSvm};
  auto trained = TrainClassifiers(examples, training);
  ASSERT_THAT(trained, IsOk());
  ASSERT_TRUE(trained->classifiers.Has(Affordance::kContainment));
  storage::ClassifierVersionRecord version;
  auto text = trained->classifiers.Serialize();
  ASSERT_THAT(text, IsOk());
  version.classifiers = *text;
  auto stored = (*store)->AddClassifierVersion(version, {}, /*serve=*/true);
  ASSERT_THAT(stored, IsOk());
  AffordanceLearner learner(store->get());
  ASSERT_THAT(learner.Start(), IsOk());
  ASSERT_NE(learner.Serving(), nullptr);

  RegistrationRequest cup{"cup", "cup", "ply", WritePlyBinary(MakeCylinder(0.04, 0.1, 32))};
  auto added = RegisterModel(**store, cup, {}, &learner);
  ASSERT_THAT(added, IsOk());
  EXPECT_FALSE(added->model.prediction.has_value());
  EXPECT_FALSE(added->model.stable_poses.empty());
  EXPECT_FALSE(added->model.stable_poses[0].evidence.empty());
  // Serving that version again would need a prediction for the cup it cannot make.
  EXPECT_THAT(learner.Rollback(*stored), StatusIs(absl::StatusCode::kFailedPrecondition));
}

TEST(ModelRecordsTest, KeepsRecordsUntilTheDatabaseChanges) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  ASSERT_THAT(SeedDemoModels(**store), IsOk());
  ModelRecords records(store->get());
  const absl::StatusOr<std::shared_ptr<const storage::ModelRecord>> can = records.Get("can");
  ASSERT_THAT(can, IsOk());
  EXPECT_EQ((*can)->name, "can");
  EXPECT_EQ((*can)->stable_poses.size(), (*store)->GetModel("can", false)->stable_poses.size());
  EXPECT_EQ(records.Get("can")->get(), can->get());  // kept, not read again
  const size_t labels = (*can)->labels.size();
  ASSERT_THAT((*store)->UpdateLabels("can", {{"sittable", {"never"}, 20.0, "+Z", ""}}, {}), IsOk());
  const absl::StatusOr<std::shared_ptr<const storage::ModelRecord>> relabelled = records.Get("can");
  ASSERT_THAT(relabelled, IsOk());
  EXPECT_NE(relabelled->get(), can->get());
  EXPECT_EQ((*relabelled)->labels.size(), (*store)->GetModel("can", false)->labels.size());
  EXPECT_EQ((*can)->labels.size(), labels);  // the old snapshot stays as it was
  EXPECT_THAT(records.Get("no such model"), StatusIs(absl::StatusCode::kNotFound));
}

TEST(AffordanceLearnerTest, LabelChangesAreValidatedBeforeAnythingIsStored) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  ASSERT_THAT(SeedDemoModels(**store), IsOk());
  AffordanceLearner learner(store->get());
  ASSERT_THAT(learner.Start(), IsOk());
  LabelChange good;
  good.affordance = Affordance::kRollable;
  good.rules = {"side"};
  LabelChange out_of_range;
  out_of_range.affordance = Affordance::kContainment;
  out_of_range.kind = LabelChange::Kind::kPerPose;
  out_of_range.per_pose = {{0, PoseLabel::kAvailable}, {500, PoseLabel::kNotAvailable}};
  EXPECT_THAT(learner.Label("can", {good, out_of_range}),
              StatusIs(absl::StatusCode::kInvalidArgument, "pose index 500 is out of range"));
  LabelChange bad_axis = good;
  bad_axis.affordance = Affordance::kSittable;
  bad_axis.rules = {"never"};
  bad_axis.up_axis = "+W";
  EXPECT_THAT(learner.Label("can", {good, bad_axis}), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(learner.Label("can", {good, good}),
              StatusIs(absl::StatusCode::kInvalidArgument, "twice"));
  EXPECT_THAT(learner.Label("nothing", {good}), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_TRUE((*store)->GetModel("can", false)->labels.empty());
  EXPECT_THAT(learner.Cancel(12345), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(learner.Rollback(3), StatusIs(absl::StatusCode::kNotFound));
}

}  // namespace
}  // namespace afford
