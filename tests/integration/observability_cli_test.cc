// Metrics, the JSON call log and graceful shutdown, on the real affordd: scraped over HTTP,
// read from its stderr, after calls through the real CLIs and a plain gRPC client.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "affordance/v1/affordance.grpc.pb.h"
#include "nlohmann/json.hpp"
#include "opencv2/imgcodecs.hpp"
#include "tests/testing/metrics_scrape.h"
#include "tests/testing/server_process.h"

namespace afford::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::StartsWith;
namespace pb = ::affordance::v1;

std::vector<json> JsonLines(const std::string& text) {
  std::vector<json> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    EXPECT_TRUE(json::accept(line)) << "not a JSON line: " << line;
    if (json::accept(line)) lines.push_back(json::parse(line));
  }
  return lines;
}

class ObservabilityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("afford_observability_");
    server_ = std::make_unique<ServerProcess>(
        "", std::vector<std::string>{"--metrics", "127.0.0.1:0", "--log-format", "json"});
    ASSERT_TRUE(server_->Start());
    const std::vector<std::string> lines = server_->StdoutLines();
    ASSERT_EQ(lines.size(), 2u);
    ASSERT_THAT(lines[1], StartsWith("affordd metrics on 127.0.0.1:"));
    metrics_ = lines[1].substr(lines[1].rfind(' ') + 1);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string dir_;
  std::unique_ptr<ServerProcess> server_;
  std::string metrics_;
};

TEST_F(ObservabilityTest, MetricsCountCallsFramesAndModels) {
  const json listed = json::parse(server_->Ctl({"--json", "model", "list"}).out);
  EXPECT_EQ(server_->Ctl({"model", "show", "no_such_model"}).exit_code, 1);
  // A frame of nothing (no table, no objects): recognised all the same.
  const std::string frame = dir_ + "/wall.png";  // 1 m everywhere, millimetres
  ASSERT_TRUE(cv::imwrite(frame, cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000))));
  const CommandResult recognised =
      server_->Afford({"recognize", frame, "--fx", "50", "--fy", "50", "--cx", "31.5", "--cy",
                       "23.5", "--depth-scale", "1000"});
  ASSERT_EQ(recognised.exit_code, 0) << recognised.err;

  const std::string text = Scrape(metrics_);
  const std::map<std::string, double> samples = Samples(text);
  for (const auto& [name, value] : samples) EXPECT_THAT(name, StartsWith("affordd_"));
  const std::string admin = "service=\"affordance.v1.ModelAdmin\"";
  EXPECT_EQ(samples.at("affordd_requests_total{code=\"OK\",method=\"ListModels\"," + admin + "}"),
            1);
  EXPECT_EQ(
      samples.at("affordd_requests_total{code=\"NOT_FOUND\",method=\"GetModel\"," + admin + "}"),
      1);
  EXPECT_EQ(samples.at("affordd_request_errors_total{code=\"NOT_FOUND\",method=\"GetModel\"," +
                       admin + "}"),
            1);
  EXPECT_EQ(samples.count("affordd_request_errors_total{code=\"OK\",method=\"ListModels\"," +
                          admin + "}"),
            0u);
  EXPECT_EQ(samples.at("affordd_request_duration_seconds_count{method=\"Recognize\",service="
                       "\"affordance.v1.Perception\"}"),
            1);
  EXPECT_EQ(samples.at("affordd_recognition_stage_seconds_count{stage=\"total\"}"), 1);
  EXPECT_EQ(samples.at("affordd_recognition_stage_seconds_count{stage=\"segment\"}"), 1);
  EXPECT_EQ(samples.at("affordd_models"), static_cast<double>(listed["models"].size()));
  EXPECT_EQ(samples.at("affordd_frames_in_flight"), 0);
  EXPECT_EQ(samples.at("affordd_frames_queued"), 0);
  EXPECT_EQ(samples.at("affordd_serving_classifier_version"), 0);
  EXPECT_EQ(samples.at("affordd_training_jobs{state=\"running\"}"), 0);
  EXPECT_EQ(samples.count("affordd_models_views_pending"), 1u);
  EXPECT_THAT(text, HasSubstr("# TYPE affordd_request_duration_seconds histogram"));
}

TEST_F(ObservabilityTest, EveryCallIsOneJsonLineWithItsRequestId) {
  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  auto stub = pb::ModelAdmin::NewStub(channel);
  grpc::ClientContext context;
  context.AddMetadata("x-request-id", "robot-7.frame-42");
  pb::GetModelRequest request;
  request.set_name("no_such_model");
  pb::Model model;
  EXPECT_EQ(stub->GetModel(&context, request, &model).error_code(), grpc::StatusCode::NOT_FOUND);
  const auto& trailing = context.GetServerTrailingMetadata();
  ASSERT_EQ(trailing.count("x-request-id"), 1u);
  EXPECT_EQ(std::string(trailing.find("x-request-id")->second.data(),
                        trailing.find("x-request-id")->second.size()),
            "robot-7.frame-42");
  EXPECT_EQ(server_->Ctl({"model", "list"}).exit_code, 0);

  std::vector<json> calls;
  for (const json& line : JsonLines(server_->StderrText())) {
    EXPECT_TRUE(line.contains("time") && line.contains("level") && line.contains("message"))
        << line;
    if (line.contains("method")) calls.push_back(line);
  }
  ASSERT_EQ(calls.size(), 2u);
  EXPECT_EQ(calls[0]["method"], "/affordance.v1.ModelAdmin/GetModel");
  EXPECT_EQ(calls[0]["code"], "NOT_FOUND");
  EXPECT_EQ(calls[0]["level"], "warning");
  EXPECT_EQ(calls[0]["request_id"], "robot-7.frame-42");
  EXPECT_THAT(calls[0]["peer"].get<std::string>(), StartsWith("ipv4:127.0.0.1:"));
  EXPECT_GE(calls[0]["duration_ms"].get<double>(), 0);
  EXPECT_EQ(calls[1]["method"], "/affordance.v1.ModelAdmin/ListModels");
  EXPECT_EQ(calls[1]["code"], "OK");
  EXPECT_FALSE(calls[1]["request_id"].get<std::string>().empty());
  EXPECT_NE(calls[1]["request_id"], calls[0]["request_id"]);
}

TEST_F(ObservabilityTest, SigtermDrainsAndExitsCleanly) {
  const int status = server_->Terminate();
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const std::vector<json> lines = JsonLines(server_->StderrText());
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back()["message"], "stopped");
}

TEST(CallLogTest, TokensNeverReachTheLog) {
  const std::string dir = MakeTempDir("afford_log_tokens_");
  const std::string token = "s3cr3t-token-of-the-admin";
  // sha256("s3cr3t-token-of-the-admin"), made by the test's own openssl.
  const CommandResult digest =
      RunCommand({"/bin/sh", "-c", "printf %s '" + token + "' | openssl dgst -sha256 -r"});
  ASSERT_EQ(digest.exit_code, 0);
  std::ofstream(dir + "/tokens") << "admin " << digest.out.substr(0, 64) << "\n";
  ServerProcess server("", {"--tokens", dir + "/tokens", "--log-format", "json"});
  ASSERT_TRUE(server.Start());
  std::ofstream(dir + "/token") << token;
  EXPECT_EQ(server.Ctl({"--token-file", dir + "/token", "model", "list"}).exit_code, 0);
  EXPECT_EQ(server.Ctl({"model", "list"}).exit_code, 1);  // no token: refused, and logged
  std::ofstream(dir + "/wrong") << "wrong-" + token;
  EXPECT_EQ(server.Ctl({"--token-file", dir + "/wrong", "model", "list"}).exit_code, 1);
  const std::string log = server.StderrText();
  EXPECT_THAT(log, HasSubstr("UNAUTHENTICATED"));
  EXPECT_EQ(log.find(token), std::string::npos) << log;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace afford::testing
