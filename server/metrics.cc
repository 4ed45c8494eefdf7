#include "server/metrics.h"

#include <google/protobuf/descriptor.h>
#include <httplib.h>
#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>

#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "console/http_listen.h"
#include "server/grpc_status.h"

namespace afford {
namespace {

// "/pkg.Service/Method" as the labels service and method, for methods this server has; any
// other path (a caller can send anything) is counted as "unknown", so that labels stay few.
std::pair<std::string, std::string> MethodLabels(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (path.size() < 4 || path[0] != '/' || slash == 0 || slash == std::string::npos) {
    return {"unknown", "unknown"};
  }
  std::string service = path.substr(1, slash - 1), method = path.substr(slash + 1);
  const bool known =
      google::protobuf::DescriptorPool::generated_pool()->FindMethodByName(
          absl::StrCat(service, ".", method)) != nullptr ||
      (service == "grpc.reflection.v1alpha.ServerReflection" && method == "ServerReflectionInfo");
  if (!known) return {"unknown", "unknown"};
  return {std::move(service), std::move(method)};
}

}  // namespace

struct ServiceMetrics::Impl {
  explicit Impl(std::function<LiveCounts()> sample_counts)
      : registry(std::make_shared<prometheus::Registry>()),
        requests(prometheus::BuildCounter()
                     .Name("affordd_requests_total")
                     .Help("Calls answered, per RPC and status code")
                     .Register(*registry)),
        errors(prometheus::BuildCounter()
                   .Name("affordd_request_errors_total")
                   .Help("Calls answered with a status other than OK, per RPC and code")
                   .Register(*registry)),
        durations(prometheus::BuildHistogram()
                      .Name("affordd_request_duration_seconds")
                      .Help("Time from a call's arrival to its status, per RPC")
                      .Register(*registry)),
        stages(prometheus::BuildHistogram()
                   .Name("affordd_recognition_stage_seconds")
                   .Help("Time of each recognition stage of a frame (and the total)")
                   .Register(*registry)),
        frames_in_flight(prometheus::BuildGauge()
                             .Name("affordd_frames_in_flight")
                             .Help("Frames being recognised now")
                             .Register(*registry)
                             .Add({})),
        frames_queued(prometheus::BuildGauge()
                          .Name("affordd_frames_queued")
                          .Help("Frames waiting for a recognition slot")
                          .Register(*registry)
                          .Add({})),
        frames_refused(prometheus::BuildCounter()
                           .Name("affordd_frames_refused_total")
                           .Help("Frames refused at once (RESOURCE_EXHAUSTED): work and queue full")
                           .Register(*registry)
                           .Add({})),
        models(prometheus::BuildGauge()
                   .Name("affordd_models")
                   .Help("Registered models")
                   .Register(*registry)
                   .Add({})),
        views_pending(prometheus::BuildGauge()
                          .Name("affordd_models_views_pending")
                          .Help("Models whose recognition views are not ready yet")
                          .Register(*registry)
                          .Add({})),
        classifier_version(prometheus::BuildGauge()
                               .Name("affordd_serving_classifier_version")
                               .Help("The serving classifier version (0: none trained)")
                               .Register(*registry)
                               .Add({})),
        jobs(prometheus::BuildGauge()
                 .Name("affordd_training_jobs")
                 .Help("Training jobs queued or running")
                 .Register(*registry)),
        jobs_queued(jobs.Add({{"state", "queued"}})),
        jobs_running(jobs.Add({{"state", "running"}})),
        snapshot_version(prometheus::BuildGauge()
                             .Name("affordd_snapshot_version")
                             .Help("The database snapshot a replica serves (0: not a replica)")
                             .Register(*registry)
                             .Add({})),
        sample(std::move(sample_counts)) {}

  void Refresh() {
    const LiveCounts now = sample ? sample() : LiveCounts{};
    std::lock_guard<std::mutex> lock(refresh_mutex);
    frames_in_flight.Set(now.frames_in_flight);
    frames_queued.Set(now.frames_queued);
    if (now.frames_refused > refused_seen) {
      frames_refused.Increment(static_cast<double>(now.frames_refused - refused_seen));
      refused_seen = now.frames_refused;
    }
    models.Set(static_cast<double>(now.models));
    views_pending.Set(static_cast<double>(now.views_pending));
    classifier_version.Set(static_cast<double>(now.serving_classifier_version));
    jobs_queued.Set(static_cast<double>(now.jobs_queued));
    jobs_running.Set(static_cast<double>(now.jobs_running));
    snapshot_version.Set(static_cast<double>(now.snapshot_version));
  }

  std::shared_ptr<prometheus::Registry> registry;
  prometheus::Family<prometheus::Counter>& requests;
  prometheus::Family<prometheus::Counter>& errors;
  prometheus::Family<prometheus::Histogram>& durations;
  prometheus::Family<prometheus::Histogram>& stages;
  prometheus::Gauge& frames_in_flight;
  prometheus::Gauge& frames_queued;
  prometheus::Counter& frames_refused;
  prometheus::Gauge& models;
  prometheus::Gauge& views_pending;
  prometheus::Gauge& classifier_version;
  prometheus::Family<prometheus::Gauge>& jobs;
  prometheus::Gauge& jobs_queued;
  prometheus::Gauge& jobs_running;
  prometheus::Gauge& snapshot_version;
  std::function<LiveCounts()> sample;
  std::mutex refresh_mutex;
  int64_t refused_seen = 0;
  httplib::Server http;
  std::thread serving;
};

absl::StatusOr<std::unique_ptr<ServiceMetrics>> ServiceMetrics::Serve(
    const std::string& address, std::function<LiveCounts()> sample) {
  auto impl = std::make_unique<Impl>(std::move(sample));
  Impl* raw = impl.get();
  // Scrapes are small GETs: nothing else is served, and no request body is read.
  impl->http.set_payload_max_length(4096);
  impl->http.set_read_timeout(5, 0);
  impl->http.new_task_queue = [] { return new httplib::ThreadPool(1); };
  impl->http.Get("/metrics", [raw](const httplib::Request&, httplib::Response& response) {
    raw->Refresh();
    response.set_content(prometheus::TextSerializer().Serialize(raw->registry->Collect()),
                         "text/plain; version=0.0.4");
  });
  absl::StatusOr<std::string> bound = BindHttp(impl->http, address, "metrics");
  if (!bound.ok()) return bound.status();
  impl->serving = std::thread([raw] { raw->http.listen_after_bind(); });
  return std::unique_ptr<ServiceMetrics>(new ServiceMetrics(std::move(impl), *std::move(bound)));
}

ServiceMetrics::ServiceMetrics(std::unique_ptr<Impl> impl, std::string address)
    : impl_(std::move(impl)), address_(std::move(address)) {}

ServiceMetrics::~ServiceMetrics() {
  impl_->http.stop();
  if (impl_->serving.joinable()) impl_->serving.join();
}

void ServiceMetrics::ObserveCall(const CallRecord& call) {
  auto [service, method] = MethodLabels(call.method);
  const std::string code = StatusCodeName(call.code);
  impl_->requests.Add({{"service", service}, {"method", method}, {"code", code}}).Increment();
  if (call.code != grpc::StatusCode::OK) {
    impl_->errors.Add({{"service", service}, {"method", method}, {"code", code}}).Increment();
  }
  static const prometheus::Histogram::BucketBoundaries kCallBuckets = {
      0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300};
  impl_->durations.Add({{"service", service}, {"method", method}}, kCallBuckets)
      .Observe(call.duration_s);
}

void ServiceMetrics::ObserveFrame(const FrameTimings& timings) {
  static const prometheus::Histogram::BucketBoundaries kStageBuckets = {
      0.001, 0.002, 0.005, 0.01, 0.02, 0.033, 0.05, 0.1, 0.2, 0.5, 1, 2, 5};
  const std::pair<const char*, double> stages[] = {{"decode", timings.decode_ms},
                                                   {"segment", timings.segment_ms},
                                                   {"recognize", timings.recognize_ms},
                                                   {"affordances", timings.affordances_ms},
                                                   {"total", timings.total_ms}};
  for (const auto& [stage, ms] : stages) {
    impl_->stages.Add({{"stage", stage}}, kStageBuckets).Observe(ms / 1000);
  }
}

}  // namespace afford
