#include "storage/model_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "storage/schema.h"
#include "tests/testing/status_matchers.h"

namespace afford::storage {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;

ModelRecord MakeRecord(const std::string& name, const std::string& hash, int poses = 2) {
  ModelRecord m;
  m.name = name;
  m.category = "mug";
  m.mesh_format = "ply";
  m.mesh_bytes = std::string(1000, 'x') + name;
  m.mesh_sha256 = hash;
  m.scale_to_m = 0.01;
  m.up_axis = "+Y";
  m.vertex_count = 8;
  m.face_count = 12;
  m.watertight = true;
  m.volume_m3 = 1e-3;
  m.hull_volume_m3 = 1.1e-3;
  m.surface_area_m2 = 0.06;
  m.center_of_mass = {0.1, 0.2, 0.3};
  m.center_of_mass_method = "solid";
  m.bbox_min = {-1, -2, -3};
  m.bbox_max = {1, 2, 3};
  m.warnings = {"first", "second"};
  for (int i = 0; i < poses; ++i) {
    StablePoseRecord p;
    p.index = i;
    p.up = Eigen::Vector3d(0, i % 2 ? -1 : 1, 0);
    p.probability = 1.0 / poses;
    p.tipping_angle_rad = 0.5;
    p.stability_margin_m = 0.05;
    p.com_height_m = 0.07;
    p.support_area_m2 = 0.01;
    p.table_from_model(0, 3) = 0.25 * i;
    p.table_from_model(1, 2) = 0.5;
    p.support_polygon = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.stable_poses.push_back(p);
  }
  return m;
}

class ModelStoreTest : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override {
    if (GetParam()) {
      path_ = (std::filesystem::temp_directory_path() /
               ("afford_store_test_" + std::to_string(::getpid()) + ".db"))
                  .string();
      std::filesystem::remove(path_);
    } else {
      path_ = ":memory:";
    }
    auto store = OpenSqliteModelStore(path_);
    ASSERT_THAT(store, IsOk());
    store_ = std::move(*store);
  }
  void TearDown() override {
    store_.reset();
    if (GetParam()) {
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path_ + suffix);
    }
  }
  std::string path_;
  std::unique_ptr<ModelStore> store_;
};

TEST_P(ModelStoreTest, AddThenGetReturnsEveryField) {
  const ModelRecord in = MakeRecord("mug1", "hash1", 3);
  auto id = store_->AddModel(in);
  ASSERT_THAT(id, IsOk());
  auto out = store_->GetModel("mug1", /*with_mesh=*/true);
  ASSERT_THAT(out, IsOk());
  EXPECT_EQ(out->id, *id);
  EXPECT_EQ(out->mesh_bytes, in.mesh_bytes);
  EXPECT_EQ(out->mesh_size, static_cast<int64_t>(in.mesh_bytes.size()));
  EXPECT_EQ(out->mesh_sha256, "hash1");
  EXPECT_EQ(out->up_axis, "+Y");
  EXPECT_DOUBLE_EQ(out->scale_to_m, 0.01);
  EXPECT_EQ(out->center_of_mass, in.center_of_mass);
  EXPECT_EQ(out->bbox_max, in.bbox_max);
  EXPECT_EQ(out->warnings, in.warnings);
  EXPECT_EQ(out->stable_pose_count, 3);
  ASSERT_EQ(out->stable_poses.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(out->stable_poses[i].index, i);
    EXPECT_EQ(out->stable_poses[i].up, in.stable_poses[i].up);
    EXPECT_EQ(out->stable_poses[i].table_from_model, in.stable_poses[i].table_from_model);
    EXPECT_EQ(out->stable_poses[i].support_polygon, in.stable_poses[i].support_polygon);
  }
  EXPECT_FALSE(out->created_at.empty());
  auto without_mesh = store_->GetModel("mug1", /*with_mesh=*/false);
  ASSERT_THAT(without_mesh, IsOk());
  EXPECT_TRUE(without_mesh->mesh_bytes.empty());
}

TEST_P(ModelStoreTest, RevisionMovesWithEveryWriteAndOnlyThen) {
  ASSERT_THAT(store_->AddModel(MakeRecord("mug", "h1")), IsOk());
  const absl::StatusOr<int64_t> first = store_->Revision();
  ASSERT_THAT(first, IsOk());
  ASSERT_THAT(store_->GetModel("mug", false), IsOk());
  ASSERT_THAT(store_->ListModels(""), IsOk());
  EXPECT_EQ(*store_->Revision(), *first);  // reads change nothing
  ASSERT_THAT(store_->UpdateLabels("mug", {{"containment", {"upright"}, 20.0, "+Y", ""}}, {}),
              IsOk());
  const int64_t labelled = *store_->Revision();
  EXPECT_NE(labelled, *first);
  ASSERT_THAT(store_->PutSetting("k", "v"), IsOk());
  EXPECT_NE(*store_->Revision(), labelled);
  if (!GetParam()) return;  // another connection needs a file
  const int64_t before = *store_->Revision();
  {
    auto other = OpenSqliteModelStore(path_);
    ASSERT_THAT(other, IsOk());
    ASSERT_THAT((*other)->DeleteModel("mug"), IsOk());
  }
  EXPECT_NE(*store_->Revision(), before);  // a write by another connection
}

TEST_P(ModelStoreTest, DuplicatesAreRejectedAndChangeNothing) {
  ASSERT_THAT(store_->AddModel(MakeRecord("a", "h1")), IsOk());
  EXPECT_THAT(store_->AddModel(MakeRecord("a", "h2")),
              StatusIs(absl::StatusCode::kAlreadyExists, "named 'a'"));
  EXPECT_THAT(store_->AddModel(MakeRecord("b", "h1")),
              StatusIs(absl::StatusCode::kAlreadyExists, "registered as 'a'"));
  EXPECT_EQ(*store_->CountModels(), 1);
  EXPECT_THAT(store_->GetModel("b", false), StatusIs(absl::StatusCode::kNotFound));
}

TEST_P(ModelStoreTest, ReplaceKeepsTheIdAndSwapsThePoses) {
  auto id = store_->AddModel(MakeRecord("a", "h1", 2));
  ASSERT_THAT(id, IsOk());
  auto replaced = store_->ReplaceModel(MakeRecord("a", "h2", 5));
  ASSERT_THAT(replaced, IsOk());
  EXPECT_EQ(*replaced, *id);
  auto out = store_->GetModel("a", false);
  ASSERT_THAT(out, IsOk());
  EXPECT_EQ(out->mesh_sha256, "h2");
  EXPECT_EQ(out->stable_poses.size(), 5u);
  EXPECT_THAT(store_->ReplaceModel(MakeRecord("zzz", "h3")), StatusIs(absl::StatusCode::kNotFound));
}

TEST_P(ModelStoreTest, ListFiltersByCategoryAndDeleteCascades) {
  ModelRecord bowl = MakeRecord("bowl", "h2");
  bowl.category = "bowl";
  ASSERT_THAT(store_->AddModel(MakeRecord("mug", "h1")), IsOk());
  ASSERT_THAT(store_->AddModel(bowl), IsOk());
  auto all = store_->ListModels("");
  ASSERT_THAT(all, IsOk());
  ASSERT_EQ(all->size(), 2u);
  EXPECT_EQ((*all)[0].name, "bowl");
  EXPECT_EQ((*all)[0].stable_pose_count, 2);
  EXPECT_EQ(store_->ListModels("mug")->size(), 1u);
  EXPECT_THAT(store_->DeleteModel("mug"), IsOk());
  EXPECT_THAT(store_->DeleteModel("mug"), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_EQ(*store_->CountModels(), 1);
  // The same mesh may be registered again once its model is gone.
  EXPECT_THAT(store_->AddModel(MakeRecord("mug2", "h1")), IsOk());
}

TEST_P(ModelStoreTest, ViewsAreStoredReplacedAndDroppedWithTheMesh) {
  auto id = store_->AddModel(MakeRecord("mug", "h1"));
  ASSERT_THAT(id, IsOk());
  EXPECT_THAT(store_->GetModelViews(*id), StatusIs(absl::StatusCode::kNotFound));
  ModelViewsRecord views{*id, "key-1", std::string("\0\1\2views", 8), 1.5};
  ASSERT_THAT(store_->PutModelViews(views), IsOk());
  views.params_key = "key-2";
  views.data = "second";
  ASSERT_THAT(store_->PutModelViews(views), IsOk());
  auto got = store_->GetModelViews(*id);
  ASSERT_THAT(got, IsOk());
  EXPECT_EQ(got->params_key, "key-2");
  EXPECT_EQ(got->data, "second");
  EXPECT_EQ(got->seconds, 1.5);
  EXPECT_THAT(store_->PutModelViews({*id + 100, "k", "d", 0}),
              StatusIs(absl::StatusCode::kNotFound));
  // A new mesh needs new views; a deleted model has none.
  ASSERT_THAT(store_->ReplaceModel(MakeRecord("mug", "h2")), IsOk());
  EXPECT_THAT(store_->GetModelViews(*id), StatusIs(absl::StatusCode::kNotFound));
  ASSERT_THAT(store_->PutModelViews(views), IsOk());
  ASSERT_THAT(store_->DeleteModel("mug"), IsOk());
  EXPECT_THAT(store_->GetModelViews(*id), StatusIs(absl::StatusCode::kNotFound));
}

TEST_P(ModelStoreTest, PartLabelsAreStoredAndDroppedWithTheMesh) {
  ModelRecord mug = MakeRecord("mug", "h1");
  mug.part_labels = std::string("\x03\x03\x08\x01", 4);
  ASSERT_THAT(store_->AddModel(mug), IsOk());
  ASSERT_THAT(store_->AddModel(MakeRecord("plain", "h2")), IsOk());
  absl::StatusOr<ModelRecord> got = store_->GetModel("mug", false);
  ASSERT_THAT(got.status(), IsOk());
  EXPECT_EQ(got->part_labels, mug.part_labels);
  EXPECT_EQ(got->part_labelled_vertices, 4);
  absl::StatusOr<std::vector<ModelRecord>> list = store_->ListModels("");
  ASSERT_THAT(list.status(), IsOk());
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].part_labelled_vertices, 4);  // by name: mug, plain
  EXPECT_EQ((*list)[1].part_labelled_vertices, 0);
  ASSERT_THAT(store_->ReplaceModel(MakeRecord("mug", "h3")), IsOk());
  EXPECT_EQ(store_->GetModel("mug", false)->part_labels, "");
}

TEST_P(ModelStoreTest, SettingsAreUpserted) {
  EXPECT_THAT(store_->GetSetting("k"), StatusIs(absl::StatusCode::kNotFound));
  ASSERT_THAT(store_->PutSetting("k", "1"), IsOk());
  ASSERT_THAT(store_->PutSetting("k", "2"), IsOk());
  EXPECT_EQ(*store_->GetSetting("k"), "2");
}

TEST_P(ModelStoreTest, LabelsAreSetClearedAndRulesSurviveReplace) {
  ASSERT_THAT(store_->AddModel(MakeRecord("mug", "h1")), IsOk());
  AffordanceLabelRecord rule{"containment", {"upright"}, 20.0, "+Y", ""};
  AffordanceLabelRecord per_pose{"rollable", {}, 25.0, "", "0?"};
  ASSERT_THAT(store_->UpdateLabels("mug", {rule, per_pose}, {}), IsOk());
  ModelRecord got = *store_->GetModel("mug", false);
  ASSERT_EQ(got.labels.size(), 2u);
  EXPECT_EQ(got.labels[0].affordance, "containment");
  EXPECT_THAT(got.labels[0].rules, ::testing::ElementsAre("upright"));
  EXPECT_EQ(got.labels[0].tolerance_deg, 20.0);
  EXPECT_EQ(got.labels[0].up_axis, "+Y");
  EXPECT_EQ(got.labels[1].per_pose, "0?");

  // Replacing the mesh keeps the rule, drops the per-pose label (its poses are gone).
  ASSERT_THAT(store_->ReplaceModel(MakeRecord("mug", "h2", 3)), IsOk());
  got = *store_->GetModel("mug", false);
  ASSERT_EQ(got.labels.size(), 1u);
  EXPECT_EQ(got.labels[0].affordance, "containment");

  rule.rules = {"side", "upside_down"};
  ASSERT_THAT(store_->UpdateLabels("mug", {rule}, {}), IsOk());
  EXPECT_THAT(store_->GetModel("mug", false)->labels[0].rules,
              ::testing::ElementsAre("side", "upside_down"));
  ASSERT_THAT(store_->UpdateLabels("mug", {}, {"containment"}), IsOk());
  EXPECT_TRUE(store_->GetModel("mug", false)->labels.empty());
  EXPECT_THAT(store_->UpdateLabels("cup", {rule}, {}), StatusIs(absl::StatusCode::kNotFound));
}

TEST_P(ModelStoreTest, DescriptorCacheRoundTripsAndGoesWithTheModel) {
  ModelRecord m = MakeRecord("mug", "h1");
  m.descriptors = {{"k1", {1.5f, -2.0f}}};
  const int64_t id = *store_->AddModel(m);
  EXPECT_THAT(*store_->GetCachedDescriptor("k1"), ::testing::ElementsAre(1.5f, -2.0f));
  ASSERT_THAT(store_->PutCachedDescriptors(id, {{"k2", {3.0f}}}), IsOk());
  EXPECT_THAT(*store_->GetCachedDescriptor("k2"), ::testing::ElementsAre(3.0f));
  EXPECT_THAT(store_->GetCachedDescriptor("k3"), StatusIs(absl::StatusCode::kNotFound));
  ASSERT_THAT(store_->DeleteModel("mug"), IsOk());
  EXPECT_THAT(store_->GetCachedDescriptor("k1"), StatusIs(absl::StatusCode::kNotFound));
}

TEST_P(ModelStoreTest, ClassifierVersionsServePredictionsAndRollBack) {
  const int64_t mug = *store_->AddModel(MakeRecord("mug", "h1"));
  const int64_t cup = *store_->AddModel(MakeRecord("cup", "h2"));
  EXPECT_EQ(*store_->GetServingClassifierVersion(), 0);
  ClassifierVersionRecord v;
  v.training_set_sha256 = "abc";
  v.params = "{}";
  v.metrics = "[]";
  v.model_count = 2;
  v.example_count = 4;
  v.classifiers = "set-1";
  const std::vector<double> p1(12, 0.25);
  const int64_t first = *store_->AddClassifierVersion(v, {{mug, {0, p1}}}, /*serve=*/true);
  v.classifiers = "set-2";
  const std::vector<double> p2(12, 0.75);
  const int64_t second = *store_->AddClassifierVersion(v, {{mug, {0, p2}}, {cup, {0, p2}}}, true);
  EXPECT_GT(second, first);
  EXPECT_EQ(*store_->GetServingClassifierVersion(), second);
  ModelRecord got = *store_->GetModel("mug", false);
  ASSERT_TRUE(got.prediction.has_value());
  EXPECT_EQ(got.prediction->classifier_version, second);
  EXPECT_EQ(got.prediction->available_probability, p2);

  // Roll back: the first version predicted nothing for the cup, so that comes along.
  ASSERT_THAT(store_->ServeClassifierVersion(first, {{cup, {0, p1}}}), IsOk());
  EXPECT_EQ(store_->GetModel("mug", false)->prediction->available_probability, p1);
  EXPECT_EQ(store_->GetModel("cup", false)->prediction->available_probability, p1);
  const auto versions = *store_->ListClassifierVersions();
  ASSERT_EQ(versions.size(), 2u);
  EXPECT_TRUE(versions[0].serving);
  EXPECT_FALSE(versions[1].serving);
  EXPECT_TRUE(versions[1].classifiers.empty());  // the blob only with Get
  EXPECT_EQ(store_->GetClassifierVersion(second)->classifiers, "set-2");
  EXPECT_THAT(store_->ServeClassifierVersion(99, {}), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_EQ(*store_->GetServingClassifierVersion(), first);
}

TEST_P(ModelStoreTest, JobsAreTrackedAndUnfinishedOnesFailOnRestart) {
  const int64_t a = *store_->CreateJob("retrain", "{\"folds\":2}");
  const int64_t b = *store_->CreateJob("retrain", "{}");
  JobRecord job = *store_->GetJob(a);
  EXPECT_EQ(job.state, "queued");
  EXPECT_EQ(job.params, "{\"folds\":2}");
  job.state = "succeeded";
  job.progress = 1;
  job.classifier_version = 3;
  job.finished_at = "2026-01-01T00:00:00Z";
  ASSERT_THAT(store_->UpdateJob(job), IsOk());
  EXPECT_EQ(store_->GetJob(a)->classifier_version, 3);
  EXPECT_EQ(*store_->FailUnfinishedJobs("server restarted"), 1);
  EXPECT_EQ(store_->GetJob(b)->state, "failed");
  EXPECT_EQ(store_->GetJob(b)->message, "server restarted");
  EXPECT_EQ(store_->GetJob(a)->state, "succeeded");
  EXPECT_EQ(store_->ListJobs()->front().id, b);  // newest first
  EXPECT_THAT(store_->GetJob(77), StatusIs(absl::StatusCode::kNotFound));
}

INSTANTIATE_TEST_SUITE_P(MemoryAndFile, ModelStoreTest, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "File" : "Memory"; });

class SqliteFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (std::filesystem::temp_directory_path() /
             ("afford_file_test_" + std::to_string(::getpid()) + ".db"))
                .string();
    Remove();
  }
  void TearDown() override { Remove(); }
  void Remove() {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path_ + suffix);
  }
  std::string path_;
};

TEST_F(SqliteFileTest, ModelsSurviveReopening) {
  {
    auto store = OpenSqliteModelStore(path_);
    ASSERT_THAT(store, IsOk());
    ASSERT_THAT((*store)->AddModel(MakeRecord("kept", "h1", 4)), IsOk());
  }
  auto store = OpenSqliteModelStore(path_);
  ASSERT_THAT(store, IsOk());
  auto model = (*store)->GetModel("kept", true);
  ASSERT_THAT(model, IsOk());
  EXPECT_EQ(model->stable_poses.size(), 4u);
}

TEST_F(SqliteFileTest, DiskFullLeavesNothingBehind) {
  SqliteOptions options;
  auto store = OpenSqliteModelStore(path_, options);
  ASSERT_THAT(store, IsOk());
  ASSERT_THAT((*store)->AddModel(MakeRecord("small", "h1")), IsOk());
  store->reset();
  options.max_page_count = 12;  // a few pages beyond what the schema and one model use
  store = OpenSqliteModelStore(path_, options);
  ASSERT_THAT(store, IsOk());
  ModelRecord big = MakeRecord("big", "h2", 3);
  big.mesh_bytes = std::string(200000, 'y');
  EXPECT_THAT((*store)->AddModel(big), StatusIs(absl::StatusCode::kResourceExhausted));
  EXPECT_THAT((*store)->GetModel("big", false), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_EQ(*(*store)->CountModels(), 1);
}

TEST_F(SqliteFileTest, AFileThatIsNoDatabaseIsDataLoss) {
  std::ofstream(path_) << std::string(8192, 'j');
  EXPECT_THAT(OpenSqliteModelStore(path_), StatusIs(absl::StatusCode::kDataLoss));
}

TEST_F(SqliteFileTest, ANewerSchemaIsRefused) {
  ASSERT_THAT(OpenSqliteModelStore(path_), IsOk());
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version = 999", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  EXPECT_THAT(OpenSqliteModelStore(path_),
              StatusIs(absl::StatusCode::kFailedPrecondition, "newer"));
}

// A database left at any earlier version (each migration applied by hand, as an older build
// did) opens at the current version, with every table of the current schema usable.
TEST_F(SqliteFileTest, EveryOlderVersionMigratesToTheCurrentOne) {
  const std::vector<std::string>& migrations = SchemaMigrations();
  ASSERT_EQ(CurrentSchemaVersion(), static_cast<int>(migrations.size()));
  for (size_t version = 0; version < migrations.size(); ++version) {
    SCOPED_TRACE(version);
    Remove();
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    for (size_t m = 0; m < version; ++m) {
      ASSERT_EQ(sqlite3_exec(db, migrations[m].c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << m;
    }
    const std::string set = "PRAGMA user_version = " + std::to_string(version);
    ASSERT_EQ(sqlite3_exec(db, set.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
    auto store = OpenSqliteModelStore(path_);
    ASSERT_THAT(store, IsOk());
    EXPECT_THAT((*store)->ListModels(""), IsOk());
    EXPECT_THAT((*store)->ListClassifierVersions(), IsOk());
    store->reset();
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    int reached = -1;
    sqlite3_exec(
        db, "PRAGMA user_version",
        [](void* out, int, char** values, char**) {
          *static_cast<int*>(out) = std::atoi(values[0]);
          return 0;
        },
        &reached, nullptr);
    sqlite3_close(db);
    EXPECT_EQ(reached, CurrentSchemaVersion());
  }
}

}  // namespace
}  // namespace afford::storage
