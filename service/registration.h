#pragma once
// Registering a mesh: analyse it (core), then store it with its stable poses (storage) in one
// transaction. Transport-free, so the gRPC service, the demo seeding and tests share it.

#include <atomic>
#include <functional>
#include <string>

#include "absl/status/statusor.h"
#include "core/affordance/computed_evidence.h"
#include "core/geometry/part_labels.h"
#include "core/parts/part_label_import.h"
#include "core/stable_poses/stable_poses.h"
#include "storage/model_store.h"

namespace afford {
class AffordanceLearner;
}

namespace afford {

struct RegistrationRequest {
  std::string name;
  std::string category;
  std::string format;  // file extension
  std::string mesh_bytes;
  double scale_to_m = 1.0;  // 0 is taken as 1
  std::string up_axis = "+Z";
  bool replace = false;
  PartLabelSource part_labels{};  // where the file's per-vertex part labels are; default none
};

// How an uploaded file is parsed and measured.
struct UploadAnalysisOptions {
  std::string format;       // file extension
  double scale_to_m = 1.0;  // 0 is taken as 1
  size_t max_faces = 20'000'000;
  size_t max_vertices = 20'000'000;  // as the file gives them, before welding
  PartLabelSource part_labels{};
  EvidenceOptions evidence;
};

// What an uploaded file gives before it is named and stored.
struct UploadAnalysis {
  // Format, scale, counts, mass properties, bounding box, warnings, part labels and the stable
  // poses with their evidence; no name, category, upload bytes or predictions.
  storage::ModelRecord record;
  TriangleMesh mesh;        // as imported: welded, scaled to metres
  double analysis_ms = 0;   // import, checks, mass properties, hull, stable poses, part labels
  double evidence_ms = 0;   // computed affordance evidence in every stable pose
  double isolation_ms = 0;  // starting the child process and passing files (0 in process)
};

// Parses and measures `mesh_bytes` in this process. INVALID_ARGUMENT for a bad mesh or labels.
absl::StatusOr<UploadAnalysis> AnalyseUpload(std::string_view mesh_bytes,
                                             const UploadAnalysisOptions& options);
// AnalyseUpload or a stand-in for it (service/isolated_analysis.h runs it in a child process).
using UploadAnalyser = std::function<absl::StatusOr<UploadAnalysis>(
    std::string_view mesh_bytes, const UploadAnalysisOptions& options)>;

struct RegistrationLimits {
  size_t max_faces = 20'000'000;
  size_t max_vertices = 20'000'000;
  EvidenceOptions evidence;  // how each stable pose's affordance evidence is computed
  UploadAnalyser analyser;   // empty: AnalyseUpload in this process
};

struct RegistrationResult {
  storage::ModelRecord model;  // as stored, without mesh bytes
  bool replaced = false;
  double analysis_ms = 0;   // import, checks, mass properties, hull, stable poses
  double evidence_ms = 0;   // computed affordance evidence in every stable pose
  double isolation_ms = 0;  // the child process of an isolated analysis, beyond its work
  double predict_ms = 0;    // pose descriptors and classifiers (0 with none serving)
  double store_ms = 0;      // the database transaction
};

// INVALID_ARGUMENT for a bad name, axis, mesh or part labels (nothing stored); ALREADY_EXISTS for a
// taken name (unless `replace`) or an identical mesh registered under another name. With a
// `learner` whose classifiers serve, the model's affordances are predicted and stored with it.
absl::StatusOr<RegistrationResult> RegisterModel(storage::ModelStore& store,
                                                 RegistrationRequest request,
                                                 const RegistrationLimits& limits = {},
                                                 const AffordanceLearner* learner = nullptr);

// Names are what scripts and file stems use: 1..128 of letters, digits, '_', '-', '.'.
absl::Status ValidateModelName(const std::string& name);

// Registers the procedural demo models once per database (a setting records it), so that a
// user who deletes them does not get them back on restart. Returns how many were added.
// Their evidence is computed with `evidence`, the server's settings.
absl::StatusOr<int> SeedDemoModels(storage::ModelStore& store,
                                   const EvidenceOptions& evidence = {});

// Computes and stores the evidence of every stored model whose poses have none (stored before
// evidence existed), and of every model when the last run used other settings or an older
// algorithm (a database setting records which), checking `stop` between models. Returns how
// many were filled; a model deleted or replaced meanwhile is skipped.
absl::StatusOr<int> FillMissingEvidence(storage::ModelStore& store, const EvidenceOptions& options,
                                        const std::atomic<bool>& stop);

// Rebuilds a stable pose from its stored record (for rendering).
StablePose ToStablePose(const storage::StablePoseRecord& record);

}  // namespace afford
