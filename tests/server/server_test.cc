#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "server/config.h"
#include "service/affordance_learner.h"
#include "service/model_records.h"
#include "service/registration.h"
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
  EXPECT_THAT(ParseServerFlags({"--db"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "needs a value"));
  EXPECT_THAT(ParseServerFlags({"--max-mesh-mb=lots"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "integer"));
  ServerConfig config;
  EXPECT_THAT(ApplyConfigText("listen 127.0.0.1:1\n", config),
              StatusIs(absl::StatusCode::kInvalidArgument, "config line 1"));
}

}  // namespace
}  // namespace afford
