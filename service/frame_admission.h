#pragma once
// Admission control for frame work (recognition, pose refinement, annotation, label images):
// at most `in_work` frames are worked on at once and at most `queued` more wait for a slot; a
// frame beyond both is refused at once with a retry hint, so that a burst of robots raises
// nobody's latency without bound and holds no unbounded memory. Thread-safe.

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>

#include "absl/status/statusor.h"

namespace afford {

struct AdmissionLimits {
  int in_work = 2;  // frames recognised at once (default: the cores)
  int queued = 4;   // frames waiting for a slot
};

// INVALID_ARGUMENT unless 1 <= in_work <= 256 and 0 <= queued <= 4096.
absl::Status ValidateAdmissionLimits(const AdmissionLimits& limits);

struct AdmissionCounts {
  int in_work = 0;
  int queued = 0;
  int64_t admitted = 0;
  int64_t rejected = 0;  // refused because work and queue were full
  int64_t expired = 0;   // deadline passed or caller gone while queued
};

class FrameAdmission {
 public:
  explicit FrameAdmission(AdmissionLimits limits) : limits_(limits) {}

  // Holds a slot until destroyed.
  class Ticket {
   public:
    Ticket(Ticket&& other) noexcept : owner_(other.owner_), start_(other.start_) {
      other.owner_ = nullptr;
    }
    Ticket& operator=(Ticket&&) = delete;
    ~Ticket();

   private:
    friend class FrameAdmission;
    Ticket(FrameAdmission* owner, std::chrono::steady_clock::time_point start)
        : owner_(owner), start_(start) {}
    FrameAdmission* owner_;
    std::chrono::steady_clock::time_point start_;
  };

  // A slot now, or after waiting in the queue. RESOURCE_EXHAUSTED when work and queue are full
  // (`retry_after_ms` is then set to how long the frames ahead take, by recent frames);
  // DEADLINE_EXCEEDED or CANCELLED when `deadline` passes or `cancelled()` becomes true while
  // waiting.
  absl::StatusOr<Ticket> Admit(std::chrono::steady_clock::time_point deadline,
                               const std::function<bool()>& cancelled, int* retry_after_ms);

  AdmissionCounts Counts() const;
  const AdmissionLimits& limits() const { return limits_; }

 private:
  void Release(std::chrono::steady_clock::duration worked);

  const AdmissionLimits limits_;
  mutable std::mutex mutex_;
  std::condition_variable freed_;
  AdmissionCounts counts_;
  double typical_frame_ms_ = 100;  // moving average of the work per frame
  std::chrono::steady_clock::time_point last_trim_{};
};

}  // namespace afford
