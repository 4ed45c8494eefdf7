#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "absl/strings/ascii.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "server/access.h"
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

TEST(AccessTest, TokensFileLinesAreRolesAndDigests) {
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const std::string digest = Sha256Hex("secret");
  auto tokens = ParseTokens("# fleet\nadmin " + digest + "\n\n  robot " +
                            absl::AsciiStrToUpper(digest) + "  # arm 7\n");
  ASSERT_THAT(tokens, IsOk());
  ASSERT_EQ(tokens->size(), 2u);
  EXPECT_EQ((*tokens)[0].role, Role::kAdmin);
  EXPECT_EQ((*tokens)[1].role, Role::kRobot);
  EXPECT_EQ((*tokens)[0].sha256, (*tokens)[1].sha256);
  EXPECT_THAT(ParseTokens("admin " + digest + "\nroot " + digest + "\n"),
              StatusIs(absl::StatusCode::kInvalidArgument, "tokens line 2"));
  EXPECT_THAT(ParseTokens("robot " + digest.substr(1) + "\n"),
              StatusIs(absl::StatusCode::kInvalidArgument, "tokens line 1"));
  EXPECT_THAT(ParseTokens("robot secret\n"),
              StatusIs(absl::StatusCode::kInvalidArgument, "64 hex digits"));
  EXPECT_THAT(ParseTokens("# nothing\n"),
              StatusIs(absl::StatusCode::kInvalidArgument, "holds no token"));
}

TEST(AccessTest, OnlyLoopbackMayListenWithoutCredentials) {
  for (const char* local :
       {"127.0.0.1:50051", "127.8.0.1:0", "localhost:1", "[::1]:5", "unix:/run/affordd.sock"}) {
    EXPECT_TRUE(IsLoopbackAddress(local)) << local;
    EXPECT_EQ(ListenRefusal(local, false, false), "") << local;
  }
  for (const char* remote : {"0.0.0.0:50051", "[::]:50051", "192.168.1.4:1", "robot-hub:9"}) {
    EXPECT_FALSE(IsLoopbackAddress(remote)) << remote;
    EXPECT_THAT(ListenRefusal(remote, false, false), ::testing::HasSubstr("without credentials"));
    EXPECT_EQ(ListenRefusal(remote, true, false), "") << remote;
    EXPECT_EQ(ListenRefusal(remote, false, true), "") << remote;
  }
}

TEST(ConfigTest, AccessSettingsComeFromFlagsAndTheConfigFile) {
  ServerConfig config;
  ASSERT_THAT(
      ApplyConfigText("tokens = /etc/affordd/tokens\nallow_insecure_remote = true\n", config),
      IsOk());
  EXPECT_EQ(config.tokens_path, "/etc/affordd/tokens");
  EXPECT_TRUE(config.allow_insecure_remote);
  auto flags = ParseServerFlags({"--tls-cert", "c.pem", "--tls-key", "k.pem", "--tls-client-ca",
                                 "ca.pem", "--client-cert-roles"});
  ASSERT_THAT(flags, IsOk());
  EXPECT_TRUE(flags->client_cert_roles);
  EXPECT_EQ(flags->tls_client_ca_path, "ca.pem");
  EXPECT_THAT(ParseServerFlags({"--tls-client-ca", "ca.pem"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "needs TLS"));
  EXPECT_THAT(ParseServerFlags({"--client-cert-roles"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "needs client certificates"));
}

}  // namespace
}  // namespace afford
