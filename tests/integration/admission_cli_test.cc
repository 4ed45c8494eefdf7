// Admission control through the real server: with one frame in work and none queued, frames
// (recognised, refined, annotated or rendered into label images) sent while another is
// recognised are refused at once with a retry hint, and go through once the server is free.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "client/affordance_client.h"
#include "tests/testing/demo_models_in_server.h"
#include "tests/testing/server_process.h"
#include "tests/testing/time_scale.h"

namespace afford::testing {
namespace {

namespace pb = ::affordance::v1;
using ::testing::HasSubstr;

// A floor seen from above at 1-1.5 m with 36 small boxes on it, `side` x `side` pixels of 16-bit
// millimetres: a second or more of work at 3000 x 3000, well under the message limit.
pb::RecognizeRequest FloorFrame(int side) {
  pb::RecognizeRequest request;
  pb::DepthFrame* frame = request.mutable_frame();
  frame->set_width_px(side);
  frame->set_height_px(side);
  frame->set_encoding(pb::DEPTH_16UC1);
  const double f = 0.9 * side;
  frame->mutable_intrinsics()->set_fx_px(f);
  frame->mutable_intrinsics()->set_fy_px(f);
  frame->mutable_intrinsics()->set_cx_px(side / 2.0);
  frame->mutable_intrinsics()->set_cy_px(side / 2.0);
  std::string data(2 * static_cast<size_t>(side) * side, '\0');
  for (int v = 0; v < side; ++v) {
    for (int u = 0; u < side; ++u) {
      const double y = (v - side / 2.0) / f;
      double depth_m = 1.25 + 0.25 * y;  // a tilted floor
      const double x = (u - side / 2.0) / f;
      // A grid of 6 x 6 boxes, 10 cm apart.
      const double cell_x = x * 1.25 * 10 - std::floor(x * 1.25 * 10);
      const double cell_y = y * 1.25 * 10 - std::floor(y * 1.25 * 10);
      if (std::abs(x) < 0.24 && std::abs(y) < 0.24 && cell_x < 0.5 && cell_y < 0.5) {
        depth_m -= 0.05;
      }
      const uint16_t mm = static_cast<uint16_t>(std::lround(depth_m * 1000));
      data[2 * (static_cast<size_t>(v) * side + u)] = static_cast<char>(mm & 0xff);
      data[2 * (static_cast<size_t>(v) * side + u) + 1] = static_cast<char>(mm >> 8);
    }
  }
  frame->set_data(std::move(data));
  return request;
}

TEST(AdmissionCli, AFrameBeyondTheLimitsIsRefusedWithARetryHint) {
  ServerProcess server("", {"--no-demo-models", "--frames-in-work", "1", "--frames-queued", "0"});
  ASSERT_TRUE(server.Start());
  // A model with views, so that the box is matched, not skipped.
  std::string error;
  std::vector<KnownModel> models;
  ASSERT_TRUE(RegisterDemoModels(server, MakeTempDir("admission_models"), {"box"}, {"--wait"},
                                 &models, &error))
      << error;
  client::ClientOptions options;
  options.server = server.address();
  options.deadline_s *= kTimeScale;  // the client's own 600 s is for a plain build
  client::AffordanceClient client(options);
  ASSERT_TRUE(client.WaitUntilServing(30 * kTimeScale));

  // Four robots send a frame each at once: one is recognised (about a second of work), the
  // others arrive while it is and are refused at once.
  const pb::RecognizeRequest big = FloorFrame(3000);
  std::vector<grpc::Status> answers(4);
  std::vector<double> seconds(answers.size());
  std::vector<std::thread> robots;
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < answers.size(); ++i) {
    robots.emplace_back([&, i] {
      pb::RecognizeResponse response;
      answers[i] = client.Recognize(big, &response);
      seconds[i] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    });
  }
  for (std::thread& robot : robots) robot.join();
  int recognised = 0, refused = 0;
  double slowest_recognised = 0, slowest_refused = 0;
  for (size_t i = 0; i < answers.size(); ++i) {
    if (answers[i].ok()) {
      ++recognised;
      slowest_recognised = std::max(slowest_recognised, seconds[i]);
      continue;
    }
    ++refused;
    slowest_refused = std::max(slowest_refused, seconds[i]);
    EXPECT_EQ(answers[i].error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_THAT(answers[i].error_message(),
                HasSubstr("the server is busy: 1 frames in work and 0 waiting, its limits "
                          "(affordd --frames-in-work 1, --frames-queued 0); retry in about"));
  }
  EXPECT_GE(recognised, 1);
  EXPECT_GE(refused, 1);
  // Refused at once, not after waiting for the work ahead.
  EXPECT_LT(slowest_refused, slowest_recognised);
  pb::RecognizeResponse response;
  // Free again: the same frame goes through.
  EXPECT_TRUE(client.Recognize(FloorFrame(64), &response).ok());
}

// Pose refinement, label images and annotated frames are frames' work too: while a frame is
// recognised (one in work, none queued) each is refused with the same retry hint; once the
// server is free, each gets its own answer (here: what its empty request lacks).
TEST(AdmissionCli, EveryKindOfFrameWorkWaitsForASlot) {
  ServerProcess server("", {"--no-demo-models", "--frames-in-work", "1", "--frames-queued", "0"});
  ASSERT_TRUE(server.Start());
  std::string error;
  std::vector<KnownModel> models;
  ASSERT_TRUE(RegisterDemoModels(server, MakeTempDir("admission_kinds"), {"box"}, {"--wait"},
                                 &models, &error))
      << error;
  auto channel = grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  auto perception = pb::Perception::NewStub(channel);
  // Each of the three calls with an empty request: its status.
  auto refine = [&] {
    grpc::ClientContext context;
    pb::RefinePoseResponse response;
    return perception->RefinePose(&context, pb::RefinePoseRequest(), &response);
  };
  auto render = [&] {
    grpc::ClientContext context;
    pb::RenderLabelsResponse response;
    return perception->RenderLabels(&context, pb::RenderLabelsRequest(), &response);
  };
  auto annotate = [&] {
    grpc::ClientContext context;
    auto stream = perception->AnnotateSequence(&context);
    pb::AnnotateFrameRequest first;
    first.set_frame_id(7);
    first.mutable_setup()->set_marker_length_m(0.05);
    stream->Write(first);
    stream->WritesDone();
    pb::AnnotateFrameResponse response;
    while (stream->Read(&response)) {
    }
    return stream->Finish();
  };

  grpc::Status recognised;
  std::thread robot([&] {
    client::ClientOptions options;
    options.server = server.address();
    options.deadline_s *= kTimeScale;
    client::AffordanceClient client(options);
    pb::RecognizeResponse response;
    recognised = client.Recognize(FloorFrame(3000), &response);
  });
  // Refinement is asked until it is refused, which it is once the frame is in work (at most
  // 30 s); the other two kinds are asked at once after it, while the frame is still in work
  // (it takes about a second). Its own call, not a metrics scrape, says the frame is in work:
  // under a sanitizer a scrape can take longer than the frame.
  grpc::Status refine_busy;
  const auto give_up = DeadlineIn(std::chrono::seconds(30));
  do {
    refine_busy = refine();
    if (refine_busy.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  } while (std::chrono::steady_clock::now() < give_up);
  const grpc::Status render_busy = render(), annotate_busy = annotate();
  robot.join();
  const std::string busy =
      "the server is busy: 1 frames in work and 0 waiting, its limits (affordd --frames-in-work "
      "1, --frames-queued 0); retry in about";
  ASSERT_EQ(refine_busy.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
      << "the frame never went into work: " << refine_busy.error_message();
  ASSERT_TRUE(recognised.ok()) << recognised.error_message();
  EXPECT_THAT(refine_busy.error_message(), HasSubstr(busy));
  EXPECT_EQ(render_busy.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(render_busy.error_message(), HasSubstr(busy));
  EXPECT_EQ(annotate_busy.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(annotate_busy.error_message(), HasSubstr("frame 7: " + busy));

  const grpc::Status refine_free = refine(), render_free = render(), annotate_free = annotate();
  EXPECT_EQ(refine_free.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(refine_free.error_message(), HasSubstr("needs a depth frame"));
  EXPECT_EQ(render_free.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(render_free.error_message(), HasSubstr("camera intrinsics need fx_px > 0"));
  EXPECT_EQ(annotate_free.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(annotate_free.error_message(), HasSubstr("frame 7: "));
  EXPECT_THAT(annotate_free.error_message(), ::testing::Not(HasSubstr("busy")));
}

TEST(AdmissionCli, LimitsOutOfRangeStopTheServerAtStart) {
  const std::string dir = MakeTempDir("admission_start");
  const CommandResult zero = RunCommand(
      {AffordDPath(), "--listen", "127.0.0.1:0", "--db", dir + "/m.db", "--frames-in-work", "300"},
      30);
  EXPECT_EQ(zero.exit_code, 2);
  EXPECT_THAT(zero.err, HasSubstr("frames in work is 300; it must be 1 to 256"));
  // Refused before anything is opened or seeded.
  EXPECT_FALSE(std::filesystem::exists(dir + "/m.db"));
}

}  // namespace
}  // namespace afford::testing
