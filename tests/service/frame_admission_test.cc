#include "service/frame_admission.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <optional>
#include <thread>

#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;
using Clock = std::chrono::steady_clock;

const auto kNoDeadline = Clock::time_point::max();

TEST(FrameAdmissionTest, WorkThenQueueThenRefusalWithARetryHint) {
  FrameAdmission admission({/*in_work=*/1, /*queued=*/1});
  std::optional<absl::StatusOr<FrameAdmission::Ticket>> first;
  first.emplace(admission.Admit(kNoDeadline, nullptr, nullptr));
  ASSERT_THAT(*first, IsOk());

  std::atomic<bool> second_admitted{false};
  std::thread second([&] {
    absl::StatusOr<FrameAdmission::Ticket> ticket = admission.Admit(kNoDeadline, nullptr, nullptr);
    EXPECT_THAT(ticket, IsOk());
    second_admitted = true;
  });
  while (admission.Counts().queued == 0) std::this_thread::yield();

  int retry_ms = 0;
  EXPECT_THAT(admission.Admit(kNoDeadline, nullptr, &retry_ms),
              StatusIs(absl::StatusCode::kResourceExhausted,
                       "the server is busy: 1 frames in work and 1 waiting"));
  EXPECT_GT(retry_ms, 0);
  EXPECT_FALSE(second_admitted);

  first.reset();  // the first frame is done: the queued one goes
  second.join();
  EXPECT_TRUE(second_admitted);
  const AdmissionCounts counts = admission.Counts();
  EXPECT_EQ(counts.in_work, 0);
  EXPECT_EQ(counts.queued, 0);
  EXPECT_EQ(counts.admitted, 2);
  EXPECT_EQ(counts.rejected, 1);
}

TEST(FrameAdmissionTest, AWaitingFrameEndsAtItsDeadlineOrWhenItsCallerLeaves) {
  FrameAdmission admission({1, 2});
  absl::StatusOr<FrameAdmission::Ticket> busy = admission.Admit(kNoDeadline, nullptr, nullptr);
  ASSERT_THAT(busy, IsOk());
  EXPECT_THAT(admission.Admit(Clock::now() + std::chrono::milliseconds(30), nullptr, nullptr),
              StatusIs(absl::StatusCode::kDeadlineExceeded, "waiting for one of the 1"));
  EXPECT_THAT(admission.Admit(
                  kNoDeadline, [] { return true; }, nullptr),
              StatusIs(absl::StatusCode::kCancelled));
  EXPECT_EQ(admission.Counts().expired, 2);
  EXPECT_EQ(admission.Counts().queued, 0);
}

TEST(FrameAdmissionTest, LimitsOutOfRangeAreRefused) {
  EXPECT_THAT(ValidateAdmissionLimits({2, 4}), IsOk());
  EXPECT_THAT(ValidateAdmissionLimits({0, 4}),
              StatusIs(absl::StatusCode::kInvalidArgument, "1 to 256"));
  EXPECT_THAT(ValidateAdmissionLimits({2, -1}),
              StatusIs(absl::StatusCode::kInvalidArgument, "0 to 4096"));
}

}  // namespace
}  // namespace afford
