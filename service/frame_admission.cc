#include "service/frame_admission.h"

#include <malloc.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace afford {

absl::Status ValidateAdmissionLimits(const AdmissionLimits& limits) {
  if (limits.in_work < 1 || limits.in_work > 256) {
    return absl::InvalidArgumentError(
        absl::StrCat("frames in work is ", limits.in_work, "; it must be 1 to 256"));
  }
  if (limits.queued < 0 || limits.queued > 4096) {
    return absl::InvalidArgumentError(
        absl::StrCat("frames queued is ", limits.queued, "; it must be 0 to 4096"));
  }
  return absl::OkStatus();
}

FrameAdmission::Ticket::~Ticket() {
  if (owner_ != nullptr) owner_->Release(std::chrono::steady_clock::now() - start_);
}

absl::StatusOr<FrameAdmission::Ticket> FrameAdmission::Admit(
    std::chrono::steady_clock::time_point deadline, const std::function<bool()>& cancelled,
    int* retry_after_ms) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (counts_.in_work < limits_.in_work) {
    ++counts_.in_work;
    ++counts_.admitted;
    return Ticket(this, std::chrono::steady_clock::now());
  }
  if (counts_.queued >= limits_.queued) {
    ++counts_.rejected;
    // The frames ahead, shared among the slots.
    const double ahead = counts_.in_work + counts_.queued;
    const int retry_ms = static_cast<int>(std::ceil(typical_frame_ms_ * ahead / limits_.in_work));
    if (retry_after_ms != nullptr) *retry_after_ms = retry_ms;
    return absl::ResourceExhaustedError(absl::StrCat(
        "the server is busy: ", counts_.in_work, " frames in work and ", counts_.queued,
        " waiting, its limits (affordd --frames-in-work ", limits_.in_work, ", --frames-queued ",
        limits_.queued, "); retry in about ", retry_ms, " ms"));
  }
  ++counts_.queued;
  const auto queued_at = std::chrono::steady_clock::now();
  // Woken by a freed slot; every 50 ms the caller is asked whether it is still there.
  while (counts_.in_work >= limits_.in_work) {
    const auto now = std::chrono::steady_clock::now();
    const bool gone = cancelled && cancelled();
    if (now >= deadline || gone) {
      --counts_.queued;
      ++counts_.expired;
      const double waited_ms = std::chrono::duration<double, std::milli>(now - queued_at).count();
      return gone ? absl::CancelledError("the caller went away while its frame waited")
                  : absl::DeadlineExceededError(absl::StrCat(
                        "the deadline passed after ", static_cast<int>(waited_ms),
                        " ms waiting for one of the ", limits_.in_work, " recognition slots"));
    }
    freed_.wait_until(lock, std::min(deadline, now + std::chrono::milliseconds(50)));
  }
  --counts_.queued;
  ++counts_.in_work;
  ++counts_.admitted;
  return Ticket(this, std::chrono::steady_clock::now());
}

void FrameAdmission::Release(std::chrono::steady_clock::duration worked) {
  bool idle = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    --counts_.in_work;
    const double ms = std::chrono::duration<double, std::milli>(worked).count();
    typical_frame_ms_ = 0.8 * typical_frame_ms_ + 0.2 * ms;
    const auto now = std::chrono::steady_clock::now();
    idle =
        counts_.in_work == 0 && counts_.queued == 0 && now - last_trim_ > std::chrono::seconds(2);
    if (idle) last_trim_ = now;
  }
  freed_.notify_one();
  // After a burst the allocator keeps the frames' memory; idle is the moment to hand it back
  // (at most every 2 s: a robot streaming alone makes the server idle after every frame).
  if (idle) malloc_trim(0);
}

AdmissionCounts FrameAdmission::Counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

}  // namespace afford
