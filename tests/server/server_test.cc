#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/mesh_io.h"
#include "core/procedural_meshes.h"
#include "server/config.h"
#include "server/registration.h"
#include "storage/model_store.h"
#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;

TEST(ConfigTest, FlagsOverrideTheConfigFile) {
  const std::string path = std::filesystem::temp_directory_path() / "affordd_config_test.conf";
  std::ofstream(path) << "# comment\nlisten = 0.0.0.0:7000\ndb = /tmp/a.db\ndemo_models = false\n";
  auto config = ParseServerFlags({"--listen", "127.0.0.1:0", "--config", path});
  ASSERT_THAT(config, IsOk());
  EXPECT_EQ(config->listen, "127.0.0.1:0");
  EXPECT_EQ(config->db_path, "/tmp/a.db");
  EXPECT_FALSE(config->demo_models);
  std::filesystem::remove(path);
}

TEST(ConfigTest, BadFlagsSayWhatIsExpected) {
  EXPECT_THAT(ParseServerFlags({"--listen", "nowhere"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "HOST:PORT"));
  EXPECT_THAT(ParseServerFlags({"--colour", "red"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "unknown setting 'colour'"));
  EXPECT_THAT(ParseServerFlags({"--db"}), StatusIs(absl::StatusCode::kInvalidArgument, "needs a value"));
  EXPECT_THAT(ParseServerFlags({"--max-mesh-mb=lots"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "integer"));
  ServerConfig config;
  EXPECT_THAT(ApplyConfigText("listen 127.0.0.1:1\n", config),
              StatusIs(absl::StatusCode::kInvalidArgument, "config line 1"));
}

TEST(RegistrationTest, ABrokenMeshLeavesTheStoreAsItWas) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  RegistrationRequest good{"cube", "box", "ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.1, 0.1}))};
  ASSERT_THAT(RegisterModel(**store, good), IsOk());
  RegistrationRequest broken{"flat", "", "obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"};
  EXPECT_THAT(RegisterModel(**store, broken), StatusIs(absl::StatusCode::kInvalidArgument));
  RegistrationRequest bad_name{"a/b", "", "ply", good.mesh_bytes};
  EXPECT_THAT(RegisterModel(**store, bad_name), StatusIs(absl::StatusCode::kInvalidArgument, "'/'"));
  EXPECT_EQ(*(*store)->CountModels(), 1);
}

TEST(RegistrationTest, ReplaceSwapsTheMeshOfANamedModel) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  RegistrationRequest first{"thing", "", "ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.1, 0.1}))};
  ASSERT_THAT(RegisterModel(**store, first), IsOk());
  RegistrationRequest second{"thing", "", "ply", WritePlyBinary(MakeRegularTetrahedron(0.1))};
  EXPECT_THAT(RegisterModel(**store, second), StatusIs(absl::StatusCode::kAlreadyExists));
  second.replace = true;
  auto replaced = RegisterModel(**store, second);
  ASSERT_THAT(replaced, IsOk());
  EXPECT_TRUE(replaced->replaced);
  EXPECT_EQ(replaced->model.stable_poses.size(), 4u);
}

TEST(RegistrationTest, DemoModelsAreSeededOnce) {
  auto store = storage::OpenSqliteModelStore(":memory:");
  ASSERT_THAT(store, IsOk());
  auto first = SeedDemoModels(**store);
  ASSERT_THAT(first, IsOk());
  EXPECT_EQ(*first, 9);
  ASSERT_THAT((*store)->DeleteModel("mug"), IsOk());
  EXPECT_EQ(*SeedDemoModels(**store), 0);
  EXPECT_EQ(*(*store)->CountModels(), 8);
}

}  // namespace
}  // namespace afford
