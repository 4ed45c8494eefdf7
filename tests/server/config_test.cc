#include "server/config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "core/logging/log.h"
#include "nlohmann/json.hpp"
#include "server/call_observer.h"
#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;
namespace fs = std::filesystem;

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = fs::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path;
}

TEST(TomlConfigTest, StringsNumbersAndBooleansSetTheirKeys) {
  ServerConfig config;
  ASSERT_THAT(ApplyConfigText("# affordd\nlisten = \"0.0.0.0:7000\"\n"
                              "db = \"/var/lib/affordd/models.db\"  # the model database\n"
                              "demo_models = false\nmax_faces = 1_000\n"
                              "fill_small_object_mm = 25.5\nlog_format = \"json\"\n"
                              "metrics = \"127.0.0.1:9464\"\n",
                              config),
              IsOk());
  EXPECT_EQ(config.listen, "0.0.0.0:7000");
  EXPECT_EQ(config.db_path, "/var/lib/affordd/models.db");
  EXPECT_FALSE(config.demo_models);
  EXPECT_EQ(config.max_faces, 1000);
  EXPECT_DOUBLE_EQ(config.evidence.small_object_diameter_m, 0.0255);
  EXPECT_EQ(config.log_format, "json");
  EXPECT_EQ(config.metrics_listen, "127.0.0.1:9464");
  EXPECT_TRUE(config.warnings.empty());
}

TEST(TomlConfigTest, UnknownKeysAndBadValuesNameTheirLine) {
  ServerConfig config;
  EXPECT_THAT(
      ApplyConfigText("listen = \"127.0.0.1:0\"\n\ncolour = \"red\"\n", config),
      StatusIs(absl::StatusCode::kInvalidArgument, "config line 3: unknown setting 'colour'"));
  EXPECT_THAT(ApplyConfigText("demo_models = true\nmax_faces = -3\n", config),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "config line 2: 'max_faces' needs a non-negative integer"));
  EXPECT_THAT(ApplyConfigText("log_format = \"xml\"\n", config),
              StatusIs(absl::StatusCode::kInvalidArgument, "config line 1: 'log_format' is text"));
  EXPECT_THAT(ApplyConfigText("[tls]\ncert = \"a.pem\"\n", config),
              StatusIs(absl::StatusCode::kInvalidArgument, "config line 1: 'tls' needs a single"));
  EXPECT_THAT(ApplyConfigText("db = \"unterminated\n", config),
              StatusIs(absl::StatusCode::kInvalidArgument, "config line 1: not TOML"));
}

TEST(TomlConfigTest, TheOlderKeyValueFormatIsReadWithAWarning) {
  ServerConfig config;
  ASSERT_THAT(ApplyConfigText("listen = 127.0.0.1:7001\ndb = /tmp/old.db\n", config), IsOk());
  EXPECT_EQ(config.listen, "127.0.0.1:7001");
  EXPECT_EQ(config.db_path, "/tmp/old.db");
  ASSERT_EQ(config.warnings.size(), 1u);
  EXPECT_THAT(config.warnings[0], ::testing::HasSubstr("not TOML"));
}

TEST(TomlConfigTest, EnvironmentOverridesTheFileAndFlagsOverrideBoth) {
  const std::string path = WriteTemp(
      "affordd_env_test.toml", "listen = \"127.0.0.1:7002\"\nmax_faces = 10\nview_threads = 1\n");
  auto config = ParseServerFlags({"--config", path, "--view-threads", "3"},
                                 {"AFFORDD_MAX_FACES=20", "AFFORDD_VIEW_THREADS=2", "PATH=/bin"});
  ASSERT_THAT(config, IsOk());
  EXPECT_EQ(config->listen, "127.0.0.1:7002");  // the file
  EXPECT_EQ(config->max_faces, 20);             // the environment over the file
  EXPECT_EQ(config->view_threads, 3);           // the flag over both
  EXPECT_THAT(
      ParseServerFlags({}, {"AFFORDD_COLOUR=red"}),
      StatusIs(absl::StatusCode::kInvalidArgument, "$AFFORDD_COLOUR: unknown setting 'colour'"));
  EXPECT_THAT(ParseServerFlags({}, {"AFFORDD_LOG_FORMAT=yaml"}),
              StatusIs(absl::StatusCode::kInvalidArgument, "$AFFORDD_LOG_FORMAT"));
  fs::remove(path);
}

// deploy/affordd.toml is the documented example: it parses and names every key.
TEST(TomlConfigTest, TheExampleFileParsesAndDocumentsEveryKey) {
  std::ifstream in(std::string(AFFORD_SOURCE_DIR) + "/deploy/affordd.toml");
  ASSERT_TRUE(in) << "deploy/affordd.toml";
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ServerConfig config;
  ASSERT_THAT(ApplyConfigText(text, config), IsOk());
  EXPECT_TRUE(config.warnings.empty());
  for (const std::string& key : ConfigKeys()) {
    EXPECT_TRUE(std::regex_search(text, std::regex("(^|\\n)#? ?" + key + " = ")))
        << key << " is not in deploy/affordd.toml";
    // Each listed key really is a setting: whatever its value, it is not an unknown one.
    ServerConfig scratch;
    const absl::Status set = ApplyConfigText(key + " = \"x\"\n", scratch);
    EXPECT_THAT(std::string(set.message()), ::testing::Not(::testing::HasSubstr("unknown"))) << key;
  }
  EXPECT_THAT(ApplyConfigText("colour = 1\n", config),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(LogTest, JsonLinesCarryLevelMessageAndFields) {
  const std::string line = JsonLogLine(LogLevel::kWarning, "refused \xff name",
                                       {{"method", LogValue(std::string("/a.B/C"))},
                                        {"duration_ms", LogValue(12.5)},
                                        {"code", LogValue(int64_t{5})},
                                        {"replica", LogValue(true)}});
  const nlohmann::json parsed = nlohmann::json::parse(line);
  EXPECT_EQ(parsed["level"], "warning");
  EXPECT_EQ(parsed["message"], "refused \xef\xbf\xbd name");  // invalid UTF-8 replaced
  EXPECT_EQ(parsed["method"], "/a.B/C");
  EXPECT_EQ(parsed["duration_ms"], 12.5);
  EXPECT_EQ(parsed["code"], 5);
  EXPECT_EQ(parsed["replica"], true);
  EXPECT_TRUE(std::regex_match(parsed["time"].get<std::string>(),
                               std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)")));
  EXPECT_EQ(line.find('\n'), std::string::npos);
  LogFormat format;
  EXPECT_TRUE(ParseLogFormat("json", &format));
  EXPECT_EQ(format, LogFormat::kJson);
  EXPECT_FALSE(ParseLogFormat("JSON", &format));
}

TEST(CallObserverTest, OnlyShortPlainRequestIdsAreKept) {
  EXPECT_EQ(UsableRequestId("robot-7.frame_0042"), "robot-7.frame_0042");
  EXPECT_EQ(UsableRequestId(""), "");
  EXPECT_EQ(UsableRequestId(std::string(65, 'a')), "");
  EXPECT_EQ(UsableRequestId("id\nwith newline"), "");
  EXPECT_EQ(UsableRequestId("{\"json\":1}"), "");
}

}  // namespace
}  // namespace afford
