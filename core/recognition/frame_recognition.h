#pragma once
// Recognition of a frame's clusters (paper 000 §IV): each cluster described, matched to the k
// nearest model views, the last degree of freedom from the roll histogram, ICP, verification
// against the frame, set down in a stable pose, searched in stable poses when unsure; touching
// objects split. One file per stage in this folder; this is the whole.

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/frames/depth_frame.h"
#include "core/recognition/confidence.h"
#include "core/recognition/model_views.h"
#include "core/recognition/recognition_options.h"
#include "core/recognition/segmentation.h"

namespace afford {

// Another model's best fit on a cluster, for saying why it was not the answer.
struct RivalFit {
  int model = -1;                                              // index into the models given
  double score = 0, model_support = 0, cluster_explained = 0;  // as ObjectHypothesis's
};

struct ObjectHypothesis {
  int model = -1;    // index into the models given
  int cluster = -1;  // index into the segmentation's clusters
  double score = 0;  // verification: see verification.h
  double rmse_m = 0;
  double model_support = 0;      // verification's precision: the model's surface the frame confirms
  double cluster_explained = 0;  // verification's recall: the cluster's points the model explains
  // Pixels of the cluster that are this object's: all of them, or what is left when other
  // objects were split off it (see SplitOptions); `pixels` lists them (row-major indices,
  // ascending) in the answers RecognizeClusters returns.
  int cluster_pixels = 0;
  std::vector<int> pixels;
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
  // Evidence for its confidence (core/recognition/confidence.h): the best score another model
  // reached on the same points, and how far the cluster's size is from the model's seen
  // surface (ExtentsMismatch; measured only with a camera, else 0).
  double runner_up_score = 0;
  double extents_mismatch = 0;
  // The scale by which the model fits the answer's own points best (FittedScale; 1 without a
  // camera): those of `pixels`, less the parts split off it that no model explains and, for a
  // stack's lower object, what reaches above its model's top.
  double fitted_scale = 1;
  // The residual even the right pose leaves: the model's surface is kept as points
  // ModelViews::spacing_m apart, and a point of the object's surface lies on average (RMS)
  // spacing / sqrt(6) from the nearest of them.
  double sampling_rmse_m = 0;
  // The other models that fitted the cluster best among its candidates, best first (at most
  // kMaxRivals; runner_up_score is the first's score).
  std::vector<RivalFit> rivals;
};

inline constexpr int kMaxRivals = 3;

// The evidence of `h` as the confidence model reads it; its residual is compared with the
// residual a right pose leaves: the frame's measured depth noise
// (SceneSegmentation::depth_noise_at_1m) at the object's distance and the model's sampling
// (ObjectHypothesis::sampling_rmse_m) together. Near the camera the noise is small and the
// sampling dominates.
ConfidenceFeatures ConfidenceFeaturesOf(const ObjectHypothesis& h, double depth_noise_at_1m);

// Where RecognizeClusters spent its time, in seconds (summed over threads).
struct RecognitionTimings {
  double describe_s = 0, match_s = 0, align_s = 0, verify_s = 0, set_down_s = 0, search_s = 0;
  int hypotheses = 0;  // ICP runs
  void Add(const RecognitionTimings& other);
};

// Why a hypothesis was not answered: the frame contradicts it (too little of its surface
// supported), its pose sinks into the support, it is a part split off a cluster that does not
// rest on the support, it explains too little of its cluster, or its score is too low (the
// AcceptanceOptions and SplitOptions bounds); kUnsure: it was accepted, but the service found
// it less likely right than the request asks, kColourDisagrees: or the frame's colours are not
// the model's, kSizeDiffers: or its model fits best at another size (service/recognition.h).
enum class Refusal {
  kNone,
  kContradicted,
  kSinks,
  kPartNotResting,
  kExplainsTooLittle,
  kLowScore,
  kUnsure,
  kColourDisagrees,
  kSizeDiffers
};

// What recognition made of one of the segmentation's clusters.
struct ClusterOutcome {
  bool answered = false;  // an answer (a returned hypothesis) stands on it
  // The best hypothesis tried on it, answered or refused: what an unknown object resembles,
  // and why it was refused (kNone when it was answered, or none was tried).
  std::optional<ObjectHypothesis> best_tried;
  Refusal refusal = Refusal::kNone;
  int best_piece = -1;  // internal: where the best tried waits for the final acceptance
  // Parts split off an answer on it (the points that answer does not explain, clustered; see
  // SplitOptions) that no answer stands on: objects no model explains, beside or on a named
  // one. Row-major pixel indices.
  std::vector<std::vector<int>> unexplained_parts;
};

// One hypothesis per recognised cluster, best score first; `outcomes` (given) gets one entry per
// cluster of the segmentation. DEADLINE_EXCEEDED or CANCELLED when the options say so;
// INVALID_ARGUMENT when a model has no views.
absl::StatusOr<std::vector<ObjectHypothesis>> RecognizeClusters(
    const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
    const std::vector<RecognitionModel>& models, const RecognitionOptions& options,
    RecognitionTimings* timings = nullptr, std::vector<ClusterOutcome>* outcomes = nullptr);

}  // namespace afford
