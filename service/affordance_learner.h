#pragma once
// Affordance learning as a service feature (paper 000, section III): operator labels, a
// background retrain job that computes pose descriptors (cached in the database), trains and
// selects classifiers, stores them as a new version with its predictions for every model, and
// switches serving to it atomically. Transport-free: the gRPC service and tests call it.
//
// Thread-safety: every method may be called from any thread. One worker thread runs jobs in
// order; readers take a snapshot of the serving classifiers (Serving()) and keep it for as
// long as they need it, so a request never waits on training and never sees a half-switched
// version.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "core/affordance/affordance_learning.h"
#include "core/affordance/affordances.h"
#include "core/affordance/pose_descriptors.h"
#include "core/geometry/mesh.h"
#include "storage/model_store.h"

namespace afford {

struct ServingClassifiers {
  int64_t version = 0;
  ClassifierSet classifiers;
};

// One change to a model's labels for one affordance.
struct LabelChange {
  enum class Kind { kRules, kPerPose, kClear };
  Affordance affordance = Affordance::kRollable;
  Kind kind = Kind::kRules;
  std::vector<std::string> rules;  // kRules
  double tolerance_deg = 0;        // kRules; 0: 25
  std::string up_axis;             // kRules; empty: the model's
  // kPerPose: (pose index, label); poses not named keep their previous per-pose label.
  std::vector<std::pair<int, PoseLabel>> per_pose;
};

struct RetrainOptions {
  TrainingOptions training;
  PoseSelection poses;
  // Procedural models per family (sim/procedural_families.h) added to the training set, each
  // family grouped with the registered models of its category; 0: none.
  int procedural_per_family = 0;
};
inline constexpr int kMaxProceduralPerFamily = 20;

class AffordanceLearner {
 public:
  AffordanceLearner(storage::ModelStore* store, PoseDescriptorOptions descriptors = {});
  ~AffordanceLearner();  // cancels a running job and joins the worker
  AffordanceLearner(const AffordanceLearner&) = delete;
  AffordanceLearner& operator=(const AffordanceLearner&) = delete;

  // Loads the serving version, marks jobs a previous process left unfinished as failed, and
  // starts the worker. DATA_LOSS when the serving version cannot be read back. On a replica's
  // copy of the writer's database (`replica`), jobs are the writer's: they are left alone.
  absl::Status Start(bool replica = false);

  // The serving classifiers, or null before the first training.
  std::shared_ptr<const ServingClassifiers> Serving() const;

  // Validates every change first (INVALID_ARGUMENT: unknown rule, rule for the wrong
  // affordance, pose index out of range, bad axis; NOT_FOUND: unknown model), then stores
  // them all in one transaction. Returns the model as stored.
  absl::StatusOr<storage::ModelRecord> Label(const std::string& model_name,
                                             const std::vector<LabelChange>& changes);

  // For a model about to be stored: when classifiers serve, computes the descriptors they
  // need for every pose and fills `record.prediction` and `record.descriptors`.
  absl::Status PredictForNewModel(const TriangleMesh& mesh, storage::ModelRecord& record) const;

  // Queues a retrain job and returns it at once (state "queued").
  absl::StatusOr<storage::JobRecord> StartRetrain(const RetrainOptions& options);
  // A queued job is cancelled at once; a running one stops at its next check and ends
  // "cancelled"; a finished one is FAILED_PRECONDITION. NOT_FOUND for an unknown id.
  absl::StatusOr<storage::JobRecord> Cancel(int64_t job_id);
  // Switches serving to an earlier (or any) version, predicting models it has not seen.
  absl::StatusOr<storage::ClassifierVersionRecord> Rollback(int64_t version);

  // Blocks until no job is queued or running. For tests and orderly shutdown.
  void WaitIdle();

 private:
  struct QueuedJob {
    int64_t id;
    RetrainOptions options;
  };
  void WorkerLoop();
  absl::Status RunRetrain(storage::JobRecord& job, const RetrainOptions& options);
  // Per pose of `model`: the descriptors `needed` (cache, else computed from the mesh).
  // Training examples of the procedural families (options.procedural_per_family each).
  absl::StatusOr<std::vector<TrainingExample>> ProceduralExamples(const RetrainOptions& options,
                                                                  storage::JobRecord& job,
                                                                  std::string* training_identity);
  absl::StatusOr<std::vector<PoseFeatures>> FeaturesFor(const storage::ModelRecord& model,
                                                        const std::vector<int>& poses,
                                                        const std::vector<PoseDescriptor>& needed);
  absl::StatusOr<storage::PredictionRecord> Predict(
      const ServingClassifiers& serving, const std::vector<PoseFeatures>& features) const;
  absl::StatusOr<std::vector<std::pair<int64_t, storage::PredictionRecord>>> PredictMissing(
      const ServingClassifiers& serving);
  void ReportProgress(storage::JobRecord& job, double progress, const std::string& stage);

  storage::ModelStore* store_;
  const PoseDescriptorOptions descriptor_options_;

  mutable std::mutex serving_mutex_;
  std::shared_ptr<const ServingClassifiers> serving_;

  std::mutex queue_mutex_;
  std::condition_variable queue_cv_;
  std::deque<QueuedJob> queue_;
  int64_t running_job_ = 0;
  bool stopping_ = false;
  std::atomic<bool> cancel_running_{false};
  std::thread worker_;
  // Serialises label changes, rollbacks and the end of a retrain, so a version switch never
  // interleaves with another.
  std::mutex switch_mutex_;
};

// The cache key of one pose descriptor: mesh bytes, scale, pose, centre of mass and every
// descriptor parameter. Any change to one of them is a different key.
std::string DescriptorCacheKey(const storage::ModelRecord& model, int pose_index,
                               PoseDescriptor descriptor, const PoseDescriptorOptions& options);

}  // namespace afford
