#include "service/affordance_learner.h"

#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/affordance/computed_evidence.h"
#include "core/base/status_macros.h"
#include "core/geometry/mesh_io.h"
#include "core/logging/log.h"
#include "core/stable_poses/model_analysis.h"
#include "service/affordance_state.h"
#include "sim/procedural_families.h"

namespace afford {
namespace {

// Cross-validation holds out whole categories: a served choice must hold for kinds of object
// it did not see. A model without a category is a group of its own.
// The evidence descriptor from the evidence registration stored with the pose (computing it
// again is the slowest descriptor); nullopt for a pose stored before evidence existed.
std::optional<std::vector<float>> StoredEvidence(const storage::StablePoseRecord& pose,
                                                 const PoseDescriptorOptions& options) {
  const std::optional<PoseEvidence> evidence = UnpackPoseEvidence(pose.evidence);
  if (!evidence.has_value()) return std::nullopt;
  return EvidenceFeatures(*evidence, options.evidence,
                          PostureOf(pose.up, options.canonical_up, pose.com_height_m));
}

// The service's descriptor options with the model's declared up, which the evidence
// descriptor's posture is measured against (a model stored with a bad axis stands as +Z).
PoseDescriptorOptions OptionsFor(const storage::ModelRecord& model, PoseDescriptorOptions options) {
  const absl::StatusOr<Eigen::Vector3d> up =
      ParseUpAxis(model.up_axis.empty() ? "+Z" : model.up_axis);
  options.canonical_up = up.ok() ? *up : Eigen::Vector3d::UnitZ();
  return options;
}

bool ServedByEvidence(const ClassifierSet& set, Affordance affordance) {
  for (const CandidateMetrics& m : set.Selected()) {
    if (m.affordance == affordance) return m.classifier == ClassifierKind::kComputed;
  }
  return false;
}

int64_t TrainingGroup(const storage::ModelRecord& model) {
  if (model.category.empty()) return model.id;
  return -1 - static_cast<int64_t>(std::hash<std::string>()(model.category) >> 2);
}

using Clock = std::chrono::steady_clock;

std::string OptionsJson(const RetrainOptions& o) {
  nlohmann::json j;
  j["folds"] = o.training.folds;
  j["seed"] = o.training.seed;
  for (PoseDescriptor d : o.training.descriptors) j["descriptors"].push_back(PoseDescriptorName(d));
  for (ClassifierKind k : o.training.classifiers) j["classifiers"].push_back(ClassifierKindName(k));
  j["combined_descriptor"] = o.training.combined_descriptor;
  j["pose_coverage"] = o.poses.coverage;
  j["max_poses_per_model"] = o.poses.max_poses;
  j["procedural_per_family"] = o.procedural_per_family;
  return j.dump();
}

std::string MetricsJson(const std::vector<CandidateMetrics>& candidates) {
  nlohmann::json j = nlohmann::json::array();
  for (const CandidateMetrics& m : candidates) {
    j.push_back({{"affordance", AffordanceName(m.affordance)},
                 {"descriptor", m.descriptor},
                 {"classifier", ClassifierKindName(m.classifier)},
                 {"params", m.params},
                 {"cv_accuracy", m.cv_accuracy},
                 {"cv_balanced_accuracy", m.cv_balanced_accuracy},
                 {"examples", m.examples},
                 {"positives", m.positives},
                 {"selected", m.selected}});
  }
  return j.dump();
}

}  // namespace

std::string DescriptorCacheKey(const storage::ModelRecord& model, int pose_index,
                               PoseDescriptor descriptor, const PoseDescriptorOptions& options) {
  const storage::StablePoseRecord& pose = model.stable_poses.at(pose_index);
  std::string identity =
      absl::StrFormat("%s|%.17g|%.17g,%.17g,%.17g|", model.mesh_sha256, model.scale_to_m,
                      model.center_of_mass.x(), model.center_of_mass.y(), model.center_of_mass.z());
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c)
      absl::StrAppendFormat(&identity, "%.17g,", pose.table_from_model(r, c));
  }
  absl::StrAppend(&identity, "|", PoseDescriptorParamsKey(descriptor, options));
  return absl::StrCat(PoseDescriptorName(descriptor), ":", Sha256Hex(identity));
}

AffordanceLearner::AffordanceLearner(storage::ModelStore* store, PoseDescriptorOptions descriptors)
    : store_(store), descriptor_options_(descriptors) {}

AffordanceLearner::~AffordanceLearner() {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stopping_ = true;
    cancel_running_ = true;
  }
  queue_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

absl::Status AffordanceLearner::Start(bool replica) {
  if (!replica) {
    RETURN_IF_ERROR(
        store_->FailUnfinishedJobs("interrupted: the server stopped before the job finished")
            .status());
  }
  ASSIGN_OR_RETURN(const int64_t version, store_->GetServingClassifierVersion());
  if (version > 0) {
    ASSIGN_OR_RETURN(const storage::ClassifierVersionRecord record,
                     store_->GetClassifierVersion(version));
    ASSIGN_OR_RETURN(ClassifierSet set, ClassifierSet::Deserialize(record.classifiers));
    auto serving = std::make_shared<ServingClassifiers>();
    serving->version = version;
    serving->classifiers = std::move(set);
    std::lock_guard<std::mutex> lock(serving_mutex_);
    serving_ = std::move(serving);
  }
  worker_ = std::thread([this] { WorkerLoop(); });
  return absl::OkStatus();
}

std::shared_ptr<const ServingClassifiers> AffordanceLearner::Serving() const {
  std::lock_guard<std::mutex> lock(serving_mutex_);
  return serving_;
}

absl::StatusOr<storage::ModelRecord> AffordanceLearner::Label(
    const std::string& model_name, const std::vector<LabelChange>& changes) {
  ASSIGN_OR_RETURN(const storage::ModelRecord model, store_->GetModel(model_name, false));
  const int pose_count = static_cast<int>(model.stable_poses.size());
  if (changes.empty()) return absl::InvalidArgumentError("no label changes given");
  std::vector<storage::AffordanceLabelRecord> set;
  std::vector<std::string> clear;
  std::array<bool, kAffordanceCount> seen{};
  for (const LabelChange& change : changes) {
    const std::string name = AffordanceName(change.affordance);
    if (seen[static_cast<int>(change.affordance)]) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, " is labelled twice in one request; send one change per affordance"));
    }
    seen[static_cast<int>(change.affordance)] = true;
    switch (change.kind) {
      case LabelChange::Kind::kClear:
        clear.push_back(name);
        break;
      case LabelChange::Kind::kRules: {
        if (change.rules.empty()) {
          return absl::InvalidArgumentError(absl::StrCat("no rule given for ", name));
        }
        for (const std::string& rule : change.rules) {
          RETURN_IF_ERROR(ParseLabelRule(rule, change.affordance).status());
        }
        const double tolerance = change.tolerance_deg == 0 ? 25.0 : change.tolerance_deg;
        if (!(tolerance > 0 && tolerance <= 90)) {
          return absl::InvalidArgumentError(absl::StrCat(
              "tolerance for ", name, " must be in (0, 90] degrees; got ", change.tolerance_deg));
        }
        if (!change.up_axis.empty()) RETURN_IF_ERROR(ParseUpAxis(change.up_axis).status());
        set.push_back({name, change.rules, tolerance, change.up_axis, ""});
        break;
      }
      case LabelChange::Kind::kPerPose: {
        if (change.per_pose.empty()) {
          return absl::InvalidArgumentError(absl::StrCat("no pose labels given for ", name));
        }
        // Start from the stored per-pose label, if that is what the affordance has.
        std::string per_pose(pose_count, '.');
        for (const auto& stored : model.labels) {
          if (stored.affordance == name && stored.rules.empty() &&
              static_cast<int>(stored.per_pose.size()) == pose_count) {
            per_pose = stored.per_pose;
          }
        }
        for (const auto& [index, label] : change.per_pose) {
          if (index < 0 || index >= pose_count) {
            return absl::InvalidArgumentError(
                absl::StrCat("pose index ", index, " is out of range: model '", model_name,
                             "' has ", pose_count, " stable poses (0..", pose_count - 1, ")"));
          }
          per_pose[index] = PoseLabelChar(label);
        }
        // Every pose's label cleared: the affordance has none left.
        if (per_pose.find_first_not_of('.') == std::string::npos) {
          clear.push_back(name);
        } else {
          set.push_back({name, {}, 25.0, "", per_pose});
        }
        break;
      }
    }
  }
  RETURN_IF_ERROR(store_->UpdateLabels(model_name, set, clear));
  return store_->GetModel(model_name, false);
}

absl::StatusOr<storage::PredictionRecord> AffordanceLearner::Predict(
    const ServingClassifiers& serving, const std::vector<PoseFeatures>& features) const {
  storage::PredictionRecord out;
  out.classifier_version = serving.version;
  out.available_probability.reserve(features.size() * kAffordanceCount);
  for (const PoseFeatures& pose : features) {
    for (Affordance a : kAllAffordances) {
      // NaN: no classifier, or training chose the computed evidence itself, which then
      // serves as the "computed" source.
      if (!serving.classifiers.Has(a) || ServedByEvidence(serving.classifiers, a)) {
        out.available_probability.push_back(std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      ASSIGN_OR_RETURN(const double p, serving.classifiers.PredictAvailable(a, pose));
      out.available_probability.push_back(p);
    }
  }
  return out;
}

absl::Status AffordanceLearner::PredictForNewModel(const TriangleMesh& mesh,
                                                   storage::ModelRecord& record) const {
  const std::shared_ptr<const ServingClassifiers> serving = Serving();
  if (serving == nullptr) return absl::OkStatus();
  const std::vector<PoseDescriptor> needed = serving->classifiers.RequiredDescriptors();
  const PoseDescriptorOptions options = OptionsFor(record, descriptor_options_);
  std::vector<PoseFeatures> features(record.stable_poses.size());
  for (size_t i = 0; i < record.stable_poses.size(); ++i) {
    std::vector<PoseDescriptor> compute;
    for (PoseDescriptor d : needed) {
      std::optional<std::vector<float>> stored;
      if (d == PoseDescriptor::kEvidence) stored = StoredEvidence(record.stable_poses[i], options);
      if (stored.has_value()) {
        features[i][static_cast<int>(d)] = *std::move(stored);
      } else {
        compute.push_back(d);
      }
    }
    if (compute.empty()) continue;
    ASSIGN_OR_RETURN(
        const std::vector<std::vector<float>> values,
        ComputePoseDescriptors(mesh, record.center_of_mass, record.stable_poses[i].table_from_model,
                               compute, options));
    for (size_t d = 0; d < compute.size(); ++d) {
      features[i][static_cast<int>(compute[d])] = values[d];
      record.descriptors.push_back(
          {DescriptorCacheKey(record, static_cast<int>(i), compute[d], options), values[d]});
    }
  }
  absl::StatusOr<storage::PredictionRecord> prediction = Predict(*serving, features);
  if (absl::IsFailedPrecondition(prediction.status())) {
    // Classifiers trained on an earlier version's descriptors: the model is registered with
    // its labels and computed evidence, and the next retraining predicts it.
    Log(LogLevel::kWarning).With("model", record.name)
        << "no learned affordances until the classifiers are retrained: "
        << prediction.status().message();
    return absl::OkStatus();
  }
  RETURN_IF_ERROR(prediction.status());
  record.prediction = *std::move(prediction);
  return absl::OkStatus();
}

absl::StatusOr<std::vector<TrainingExample>> AffordanceLearner::ProceduralExamples(
    const RetrainOptions& options, storage::JobRecord& job, std::string* training_identity) {
  std::vector<ProceduralModel> models;
  for (const std::string& family : ProceduralFamilies()) {
    for (ProceduralModel& m :
         MakeProceduralFamily(family, options.procedural_per_family, options.training.seed)) {
      models.push_back(std::move(m));
    }
  }
  std::vector<TrainingExample> out;
  for (size_t m = 0; m < models.size(); ++m) {
    if (cancel_running_.load()) return absl::CancelledError("cancelled");
    ReportProgress(job, 0.3 * m / models.size(),
                   absl::StrCat("descriptors of procedural ", models[m].name));
    ModelAnalysisOptions analysis_options;
    analysis_options.import.format = "ply";
    ASSIGN_OR_RETURN(const ModelAnalysis analysis,
                     AnalyzeModel(WritePlyBinary(models[m].mesh), analysis_options));
    std::vector<Eigen::Vector3d> ups;
    std::vector<double> probabilities;
    for (const StablePose& p : analysis.stable.poses) {
      ups.push_back(p.up);
      probabilities.push_back(p.probability);
    }
    storage::ModelRecord as_record;  // for the group: the family is the category
    as_record.category = models[m].category;
    for (int i : SelectTrainingPoses(probabilities, options.poses)) {
      const StablePose& pose = analysis.stable.poses[i];
      TrainingExample e;
      e.group = TrainingGroup(as_record);
      for (Affordance a : kAllAffordances) {
        RuleLabel rule;
        for (const std::string& name : models[m].rules[static_cast<int>(a)]) {
          ASSIGN_OR_RETURN(const LabelRule r, ParseLabelRule(name, a));
          rule.rules.push_back(r);
        }
        const std::vector<PoseLabel> labels =
            ExpandRules(rule, {pose.up}, Eigen::Vector3d::UnitZ());
        e.target[static_cast<int>(a)] = TrainingTarget(a, labels[0], pose.tipping_angle_rad);
      }
      ASSIGN_OR_RETURN(const std::vector<std::vector<float>> values,
                       ComputePoseDescriptors(analysis.imported.mesh, analysis.mass.center_of_mass,
                                              pose.table_from_model.matrix(),
                                              options.training.descriptors, descriptor_options_));
      for (size_t d = 0; d < values.size(); ++d) {
        e.features[static_cast<int>(options.training.descriptors[d])] = values[d];
      }
      absl::StrAppend(training_identity, "\nprocedural:", models[m].name, ":", i);
      out.push_back(std::move(e));
    }
  }
  return out;
}

absl::StatusOr<std::vector<PoseFeatures>> AffordanceLearner::FeaturesFor(
    const storage::ModelRecord& model, const std::vector<int>& poses,
    const std::vector<PoseDescriptor>& needed) {
  const PoseDescriptorOptions options = OptionsFor(model, descriptor_options_);
  std::vector<PoseFeatures> out(poses.size());
  std::vector<std::pair<size_t, PoseDescriptor>> missing;
  for (size_t i = 0; i < poses.size(); ++i) {
    for (PoseDescriptor d : needed) {
      if (d == PoseDescriptor::kEvidence) {
        std::optional<std::vector<float>> stored =
            StoredEvidence(model.stable_poses[poses[i]], options);
        if (stored.has_value()) {
          out[i][static_cast<int>(d)] = *std::move(stored);
          continue;
        }
      }
      absl::StatusOr<std::vector<float>> cached =
          store_->GetCachedDescriptor(DescriptorCacheKey(model, poses[i], d, options));
      if (cached.ok()) {
        out[i][static_cast<int>(d)] = *std::move(cached);
      } else if (cached.status().code() == absl::StatusCode::kNotFound) {
        missing.emplace_back(i, d);
      } else {
        return cached.status();
      }
    }
  }
  if (missing.empty()) return out;
  ASSIGN_OR_RETURN(const storage::ModelRecord with_mesh, store_->GetModel(model.name, true));
  MeshImportOptions import;
  import.format = with_mesh.mesh_format;
  import.scale_to_m = with_mesh.scale_to_m;
  ASSIGN_OR_RETURN(const ImportedMesh mesh, ImportMesh(with_mesh.mesh_bytes, import));
  std::vector<storage::DescriptorCacheEntry> entries;
  for (size_t i = 0; i < poses.size(); ++i) {
    std::vector<PoseDescriptor> uncached;
    for (const auto& [pose, d] : missing) {
      if (pose == i) uncached.push_back(d);
    }
    if (uncached.empty()) continue;
    ASSIGN_OR_RETURN(
        const std::vector<std::vector<float>> values,
        ComputePoseDescriptors(mesh.mesh, model.center_of_mass,
                               model.stable_poses[poses[i]].table_from_model, uncached, options));
    for (size_t k = 0; k < uncached.size(); ++k) {
      out[i][static_cast<int>(uncached[k])] = values[k];
      entries.push_back({DescriptorCacheKey(model, poses[i], uncached[k], options), values[k]});
    }
  }
  RETURN_IF_ERROR(store_->PutCachedDescriptors(model.id, entries));
  return out;
}

absl::StatusOr<std::vector<std::pair<int64_t, storage::PredictionRecord>>>
AffordanceLearner::PredictMissing(const ServingClassifiers& serving) {
  std::vector<std::pair<int64_t, storage::PredictionRecord>> out;
  ASSIGN_OR_RETURN(const std::vector<storage::ModelRecord> models, store_->ListModels(""));
  const std::vector<PoseDescriptor> needed = serving.classifiers.RequiredDescriptors();
  for (const storage::ModelRecord& summary : models) {
    const absl::StatusOr<storage::PredictionRecord> have =
        store_->GetPrediction(summary.id, serving.version);
    if (have.ok()) continue;
    if (have.status().code() != absl::StatusCode::kNotFound) return have.status();
    absl::StatusOr<storage::ModelRecord> model = store_->GetModel(summary.name, false);
    if (!model.ok()) continue;  // deleted meanwhile
    std::vector<int> all(model->stable_poses.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    ASSIGN_OR_RETURN(const std::vector<PoseFeatures> features, FeaturesFor(*model, all, needed));
    ASSIGN_OR_RETURN(storage::PredictionRecord prediction, Predict(serving, features));
    out.emplace_back(model->id, std::move(prediction));
  }
  return out;
}

void AffordanceLearner::ReportProgress(storage::JobRecord& job, double progress,
                                       const std::string& stage) {
  // Persisted at most every 1%: GetJob reads the database, and a training run reports often.
  if (progress < 1.0 && progress - job.progress < 0.01 && job.message == stage) return;
  job.progress = progress;
  job.message = stage;
  (void)store_->UpdateJob(job);  // progress is advisory; the job's end is written for sure
}

absl::Status AffordanceLearner::RunRetrain(storage::JobRecord& job, const RetrainOptions& options) {
  const auto started = Clock::now();
  ReportProgress(job, 0.0, "collecting labelled models");
  ASSIGN_OR_RETURN(const std::vector<storage::ModelRecord> summaries, store_->ListModels(""));
  struct Labelled {
    storage::ModelRecord model;
    std::vector<int> poses;
    std::vector<std::array<std::optional<bool>, kAffordanceCount>> targets;
  };
  std::vector<Labelled> labelled;
  for (const storage::ModelRecord& summary : summaries) {
    absl::StatusOr<storage::ModelRecord> model = store_->GetModel(summary.name, false);
    if (!model.ok() || !HasLabels(*model)) continue;
    const PoseLabelsByAffordance labels = ExpandModelLabels(*model);
    std::vector<double> probabilities;
    for (const auto& p : model->stable_poses) probabilities.push_back(p.probability);
    Labelled entry;
    for (int i : SelectTrainingPoses(probabilities, options.poses)) {
      std::array<std::optional<bool>, kAffordanceCount> target;
      bool any = false;
      for (Affordance a : kAllAffordances) {
        const auto& l = labels[static_cast<int>(a)];
        target[static_cast<int>(a)] = TrainingTarget(a, l.empty() ? PoseLabel::kUnlabelled : l[i],
                                                     model->stable_poses[i].tipping_angle_rad);
        any |= target[static_cast<int>(a)].has_value();
      }
      if (!any) continue;
      entry.poses.push_back(i);
      entry.targets.push_back(target);
    }
    if (entry.poses.empty()) continue;
    entry.model = *std::move(model);
    labelled.push_back(std::move(entry));
  }
  if (labelled.empty()) {
    return absl::FailedPreconditionError(
        "no labelled models to train on: label some first (affordctl label ... or label import)");
  }

  std::vector<TrainingExample> examples;
  std::string training_identity = OptionsJson(options);
  for (size_t m = 0; m < labelled.size(); ++m) {
    if (cancel_running_.load()) return absl::CancelledError("cancelled");
    ReportProgress(job, 0.3 * m / labelled.size(),
                   absl::StrCat("descriptors of ", labelled[m].model.name));
    ASSIGN_OR_RETURN(
        const std::vector<PoseFeatures> features,
        FeaturesFor(labelled[m].model, labelled[m].poses, options.training.descriptors));
    for (size_t k = 0; k < features.size(); ++k) {
      TrainingExample e;
      e.group = TrainingGroup(labelled[m].model);
      e.features = features[k];
      e.target = labelled[m].targets[k];
      absl::StrAppend(&training_identity, "\n", labelled[m].model.mesh_sha256, ":",
                      labelled[m].poses[k], ":");
      for (const auto& t : e.target)
        absl::StrAppend(&training_identity, t ? (*t ? "1" : "0") : "-");
      examples.push_back(std::move(e));
    }
  }

  if (options.procedural_per_family > 0) {
    ASSIGN_OR_RETURN(std::vector<TrainingExample> procedural,
                     ProceduralExamples(options, job, &training_identity));
    for (TrainingExample& e : procedural) examples.push_back(std::move(e));
  }

  ASSIGN_OR_RETURN(TrainingResult result, TrainClassifiers(
                                              examples, options.training,
                                              [&](double f, const std::string& stage) {
                                                ReportProgress(job, 0.3 + 0.55 * f,
                                                               "training " + stage);
                                              },
                                              &cancel_running_));

  auto next = std::make_shared<ServingClassifiers>();
  next->classifiers = std::move(result.classifiers);
  // Predictions of the new version for every model, before anything switches.
  std::vector<std::pair<int64_t, storage::PredictionRecord>> predictions;
  const std::vector<PoseDescriptor> needed = next->classifiers.RequiredDescriptors();
  for (size_t m = 0; m < summaries.size(); ++m) {
    if (cancel_running_.load()) return absl::CancelledError("cancelled");
    ReportProgress(job, 0.85 + 0.13 * m / summaries.size(),
                   absl::StrCat("predicting ", summaries[m].name));
    absl::StatusOr<storage::ModelRecord> model = store_->GetModel(summaries[m].name, false);
    if (!model.ok()) continue;
    std::vector<int> all(model->stable_poses.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    ASSIGN_OR_RETURN(const std::vector<PoseFeatures> features, FeaturesFor(*model, all, needed));
    ASSIGN_OR_RETURN(storage::PredictionRecord p, Predict(*next, features));
    predictions.emplace_back(model->id, std::move(p));
  }

  storage::ClassifierVersionRecord version;
  version.job_id = job.id;
  version.training_set_sha256 = Sha256Hex(training_identity);
  version.params = OptionsJson(options);
  version.metrics = MetricsJson(result.candidates);
  version.model_count = static_cast<int>(labelled.size());
  version.example_count = static_cast<int>(examples.size());
  version.training_seconds = std::chrono::duration<double>(Clock::now() - started).count();
  ASSIGN_OR_RETURN(version.classifiers, next->classifiers.Serialize());
  {
    std::lock_guard<std::mutex> lock(switch_mutex_);
    if (cancel_running_.load()) return absl::CancelledError("cancelled");
    ASSIGN_OR_RETURN(next->version, store_->AddClassifierVersion(version, predictions, true));
    {
      std::lock_guard<std::mutex> serving_lock(serving_mutex_);
      serving_ = next;
    }
    // Models registered while this job predicted were predicted by the old version.
    ASSIGN_OR_RETURN(const auto late, PredictMissing(*next));
    if (!late.empty()) RETURN_IF_ERROR(store_->ServeClassifierVersion(next->version, late));
  }
  job.classifier_version = next->version;
  std::string summary = absl::StrCat("version ", next->version, ": ", labelled.size(), " models, ",
                                     examples.size(), " poses;");
  for (const CandidateMetrics& m : next->classifiers.Selected()) {
    absl::StrAppendFormat(&summary, " %s %s+%s (cv %.3f)", AffordanceName(m.affordance),
                          m.descriptor, ClassifierKindName(m.classifier), m.cv_accuracy);
  }
  job.message = summary;
  return absl::OkStatus();
}

void AffordanceLearner::WorkerLoop() {
  while (true) {
    QueuedJob next;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      queue_cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      next = std::move(queue_.front());
      queue_.pop_front();
      running_job_ = next.id;
      cancel_running_ = false;
    }
    absl::StatusOr<storage::JobRecord> job = store_->GetJob(next.id);
    if (job.ok()) {
      job->state = "running";
      job->started_at = UtcIso8601Now();
      (void)store_->UpdateJob(*job);
      const absl::Status status = RunRetrain(*job, next.options);
      job->finished_at = UtcIso8601Now();
      if (status.ok()) {
        job->state = "succeeded";
        job->progress = 1.0;
      } else {
        job->state = status.code() == absl::StatusCode::kCancelled ? "cancelled" : "failed";
        job->message = std::string(status.message());
      }
      (void)store_->UpdateJob(*job);
    }
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      running_job_ = 0;
    }
    queue_cv_.notify_all();
  }
}

absl::StatusOr<storage::JobRecord> AffordanceLearner::StartRetrain(const RetrainOptions& options) {
  if (options.training.folds < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("folds must be at least 2; got ", options.training.folds));
  }
  if (options.training.descriptors.empty() || options.training.classifiers.empty()) {
    return absl::InvalidArgumentError("retrain needs at least one descriptor and one classifier");
  }
  ASSIGN_OR_RETURN(const int64_t id, store_->CreateJob("retrain", OptionsJson(options)));
  // Read back before queueing: the caller gets the job as queued, whatever the worker does next.
  ASSIGN_OR_RETURN(storage::JobRecord job, store_->GetJob(id));
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    queue_.push_back({id, options});
  }
  queue_cv_.notify_all();
  return job;
}

absl::StatusOr<storage::JobRecord> AffordanceLearner::Cancel(int64_t job_id) {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    for (auto it = queue_.begin(); it != queue_.end(); ++it) {
      if (it->id != job_id) continue;
      queue_.erase(it);
      ASSIGN_OR_RETURN(storage::JobRecord job, store_->GetJob(job_id));
      job.state = "cancelled";
      job.message = "cancelled before it started";
      job.finished_at = UtcIso8601Now();
      RETURN_IF_ERROR(store_->UpdateJob(job));
      return job;
    }
    if (running_job_ == job_id) {
      cancel_running_ = true;
      return store_->GetJob(job_id);
    }
  }
  ASSIGN_OR_RETURN(const storage::JobRecord job, store_->GetJob(job_id));
  return absl::FailedPreconditionError(
      absl::StrCat("job ", job_id, " has already ended (", job.state, ")"));
}

absl::StatusOr<storage::ClassifierVersionRecord> AffordanceLearner::Rollback(int64_t version) {
  std::lock_guard<std::mutex> lock(switch_mutex_);
  ASSIGN_OR_RETURN(storage::ClassifierVersionRecord record, store_->GetClassifierVersion(version));
  ASSIGN_OR_RETURN(ClassifierSet set, ClassifierSet::Deserialize(record.classifiers));
  auto next = std::make_shared<ServingClassifiers>();
  next->version = version;
  next->classifiers = std::move(set);
  ASSIGN_OR_RETURN(const auto missing, PredictMissing(*next));
  RETURN_IF_ERROR(store_->ServeClassifierVersion(version, missing));
  {
    std::lock_guard<std::mutex> serving_lock(serving_mutex_);
    serving_ = next;
  }
  record.classifiers.clear();
  record.serving = true;
  return record;
}

void AffordanceLearner::WaitIdle() {
  std::unique_lock<std::mutex> lock(queue_mutex_);
  queue_cv_.wait(lock, [this] { return queue_.empty() && running_job_ == 0; });
}

}  // namespace afford
