#pragma once
// affordd's Prometheus endpoint: GET http://HOST:PORT/metrics, the metric types and text format
// of prometheus-cpp's core, served by cpp-httplib. Every name
// starts with affordd_ (docs/operations.md lists them):
//   calls        affordd_requests_total{service,method,code}, affordd_request_errors_total{...},
//                affordd_request_duration_seconds{service,method} (histogram)
//   recognition  affordd_recognition_stage_seconds{stage} (histogram of decode, segment,
//                recognize, affordances, total), affordd_frames_in_flight, affordd_frames_queued,
//                affordd_frames_refused_total
//   models       affordd_models, affordd_models_views_pending,
//                affordd_serving_classifier_version, affordd_training_jobs{state}
//   replicas     affordd_snapshot_version (0 on a writer)
// The live gauges are sampled when the endpoint is scraped.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/call_observer.h"
#include "service/recognition.h"

namespace afford {

// What the gauges show, sampled at each scrape.
struct LiveCounts {
  int frames_in_flight = 0;
  int frames_queued = 0;
  int64_t frames_refused = 0;  // since start (monotonic)
  int64_t models = 0;
  int64_t views_pending = 0;
  int64_t serving_classifier_version = 0;  // 0: none
  int64_t jobs_queued = 0;
  int64_t jobs_running = 0;
  int64_t snapshot_version = 0;
};

class ServiceMetrics {
 public:
  // Serves the endpoint on `address` (HOST:PORT; port 0 picks a free one). UNAVAILABLE when
  // it cannot listen there.
  static absl::StatusOr<std::unique_ptr<ServiceMetrics>> Serve(const std::string& address,
                                                               std::function<LiveCounts()> sample);
  ~ServiceMetrics();
  ServiceMetrics(const ServiceMetrics&) = delete;
  ServiceMetrics& operator=(const ServiceMetrics&) = delete;

  // HOST:PORT as bound.
  const std::string& address() const { return address_; }

  void ObserveCall(const CallRecord& call);
  void ObserveFrame(const FrameTimings& timings);

 private:
  struct Impl;
  explicit ServiceMetrics(std::unique_ptr<Impl> impl, std::string address);
  std::unique_ptr<Impl> impl_;
  std::string address_;
};

}  // namespace afford
