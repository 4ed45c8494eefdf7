#pragma once
// Recognition with view-based global descriptors (paper 000 §IV-A): every model is rendered
// from viewpoints on a tessellated sphere by the project's own rasteriser; each view's partial
// cloud is described (CVFH, VFH or ESF) with its camera roll histogram (CRH). A scene cluster
// is matched to its k nearest views, the last degree of freedom comes from the CRH, ICP refines,
// and a verification score picks the hypothesis. PCL stays inside the .cc.

#include <array>
#include <functional>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "absl/status/statusor.h"
#include "core/depth_frame.h"
#include "core/mesh.h"
#include "core/scene_segmentation.h"

namespace afford {

enum class ViewDescriptor { kCvfh, kVfh, kEsf };
// "cvfh", "vfh", "esf".
absl::StatusOr<ViewDescriptor> ParseViewDescriptor(const std::string& name);

struct ViewOptions {
  int sphere_subdivisions = 2;  // icosahedron vertices: 12 (0), 42 (1), 162 (2) viewpoints
  double min_distance_m = 0.8;  // camera distance: at least this, and 2.5 bounding radii
  double voxel_m = 0.006;       // views and clusters are downsampled to this grid
  double normal_radius_m = 0.015;
  // Views are rendered at this size with a Kinect's field of view (f = 525 at 640 px): at
  // 320 px a pixel spans 3 mm at 0.8 m, finer than the voxel grid, at a quarter of the work.
  int render_width_px = 320;
  int threads = 2;  // views are rendered and described in parallel
  // Each view keeps at most this many of its points (evenly strided) for ICP and verification.
  int max_view_points = 1000;
};

// Names every option that changes the views (not `threads`) and the algorithm's version:
// stored views made with another key are stale.
std::string ViewOptionsKey(const ViewOptions& options);

// One rendered view: its points in the render camera's frame, and per descriptor kind the
// histograms (CVFH gives one per smooth region) with the centroid and normal each belongs to,
// and the CRH of each.
struct ViewSignature {
  std::vector<float> histogram;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();
  std::array<float, 90> roll_histogram{};
};

struct ModelView {
  Eigen::Isometry3d camera_from_model = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3f> points;  // camera frame, downsampled
  std::array<std::vector<ViewSignature>, 3> signatures;  // by ViewDescriptor
};

inline constexpr size_t kPooledBins = 8;

// Histograms pooled: sums of consecutive blocks of kPooledBins bins. The L1 distance of two
// pooled histograms is a lower bound of theirs, with which matching skips most of the
// catalogue without computing its distances.
std::vector<float> PoolHistogram(const std::vector<float>& histogram);

// Every signature of one descriptor kind of a model's views, pooled, one row after the other
// in view and signature order: what matching reads for every signature of the catalogue.
struct PooledSignatures {
  size_t bins = 0;    // of every histogram of the kind
  size_t blocks = 0;  // per row: their pooled size
  std::vector<float> rows;
  std::vector<std::pair<uint32_t, uint32_t>> owners;  // per row: (view, signature)
};

// The axes (model frame, through `centre`) about which a model is round: turned about one by
// any angle, it covers itself (a can, a bottle, a bowl about their axes; a ball about every
// axis). A turn about such an axis gives the same surface, so recognition does not try it.
struct RoundAxes {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> axes;  // unit
  // Round about two axes is round about every one: a ball.
  bool Everywhere() const { return axes.size() >= 2; }
  // Whether turning about `direction` (model frame, through the centre) changes nothing.
  bool About(const Eigen::Vector3d& direction) const;
};

// Tried about each principal axis of the views' points: each of three turns (by 25, 90 and 155
// degrees: no polygon's symmetry has them all) must bring 99% of a sample of the points within
// `tolerance_m` (plus 1.5 times the points' median gap) of the points. A mug's handle, a box's
// corners, fail.
RoundAxes FindRoundAxes(const std::vector<ModelView>& views, double tolerance_m = 0.003);

struct ModelViews {
  std::vector<ModelView> views;
  // Made from the views by IndexModelViews (RenderModelViews and DeserializeModelViews call it;
  // not stored). Matching pools the signatures itself when the index is missing or stale.
  std::array<PooledSignatures, 3> pooled;  // by ViewDescriptor
  RoundAxes round;                         // none when not indexed
};

void IndexModelViews(ModelViews& views);

// A compact little-endian binary form, for the database. DATA_LOSS for bytes that are not one.
std::string SerializeModelViews(const ModelViews& views);
absl::StatusOr<ModelViews> DeserializeModelViews(std::string_view bytes);

// Where RenderModelViews spent its time (summed over threads), for the benchmarks.
struct ViewTimings {
  double render_s = 0, downsample_s = 0, normals_s = 0, cvfh_s = 0, vfh_s = 0, esf_s = 0,
         crh_s = 0;
};

// CANCELLED as soon as `cancelled` (polled between views) says so.
absl::StatusOr<ModelViews> RenderModelViews(const TriangleMesh& mesh, const ViewOptions& options = {},
                                            ViewTimings* timings = nullptr,
                                            const std::function<bool()>& cancelled = {});

struct RecognitionOptions {
  ViewDescriptor descriptor = ViewDescriptor::kCvfh;
  int k_neighbours = 5;
  // Besides the k nearest views, the nearest view of up to `max_other_models` other models is
  // a candidate too when its histogram distance is within this multiple of the nearest one's:
  // a similar model (a can beside a bottle) must not be crowded out of the k, and the work
  // per cluster must not grow with the catalogue.
  double other_model_distance_ratio = 2.0;
  int max_other_models = 4;
  int icp_iterations = 20;
  // Of the candidates' roll-aligned poses, this many go on to ICP and verification, ranked
  // by a coarse overlap check with each model's best first (ICP dominated recognition time).
  int max_icp_hypotheses = 6;
  int leader_hypotheses = 3;  // then this many more of the best model's candidates
  // Every candidate is moved by this many ICP steps on this many points before the overlap
  // check ranks it.
  int coarse_icp_iterations = 4;
  int coarse_icp_points = 50;
  int icp_points = 200;  // view points ICP uses (all are used for verification)
  double inlier_distance_m = 0.008;
  double min_score = 0.45;  // below this a cluster stays unrecognised
  // And both halves of the score must hold on their own: an object that is not in the
  // database gets some model fitted to it, which either the frame contradicts (a bottle where
  // the table shows through: low support) or which covers only part of it (a bottle on a
  // box: little of the cluster explained). On synthetic frames every correct answer clears
  // both; on the real PoseCNN frames 6 of 7 wrong answers in frame 1 do not.
  double min_model_support = 0.75;
  double min_cluster_explained = 0.6;
  // A well supported object explaining less of its cluster than this is split off it: the
  // rest, clustered again (as the segmentation does: tolerance, minimum pixels), is
  // recognised in a further round, at most max_split_rounds. The object is then judged on
  // its cluster less the parts recognised as objects themselves, so that a model explaining
  // part of an unknown object (a mug on a box's face) gains nothing from the split.
  double split_below_explained = 0.8;
  int max_split_rounds = 2;
  double split_tolerance_m = 0.015;
  int split_min_pixels = 250;
  double split_resting_m = 0.02;  // split and split-off objects reach down to the table this near
  // No answer reaches further than this below its support plane: a pose sunk into the table
  // is wrong, and a model fitted to furniture beyond the table (a chair's leg on the floor,
  // seen past the table's edge) reaches far below it. Above it is allowed: an object may
  // stand on another.
  double max_sink_m = 0.02;
  // The best hypothesis set down in its nearest stable pose is also tried turned about the
  // table normal, in this many steps of a full turn: a mug's handle or a bottle's neck may be
  // on any side. Below `confident_score` every stable pose at least `probable_pose_share`
  // probable is tried the same way: a mug lying on its side is matched to the mirror pose
  // (resting on the other side of its handle) and no turn of it reaches the right one.
  int set_down_turns = 4;
  double confident_score = 0.95;
  double probable_pose_share = 0.05;
  // A sunk best hypothesis is also tried turned about each of the model's principal axes, in
  // this many steps of a full turn (a hidden handle turned down into the table).
  int sunk_turns = 6;
  // Below `search_below_score` a cluster is also searched in the probable stable poses of up
  // to `search_models` of its candidates' models, each turned about the table normal in
  // `search_turns` steps; each model's `search_refined` best by coarse overlap are refined.
  // 0 turns: no search. An answer it finds must score `search_min_score`: with this many
  // starts some model can be made to fit part of an unknown object (a mug on a box's face).
  double search_below_score = 0.9;
  int search_turns = 12;
  int search_models = 2;
  int search_refined = 2;
  double search_min_score = 0.8;
  ViewOptions views;
  std::optional<std::chrono::steady_clock::time_point> deadline;
  std::function<bool()> cancelled;  // polled between steps; true stops with CANCELLED
  int threads = 2;                   // clusters are recognised in parallel
};

struct ObjectHypothesis {
  int model = -1;                // index into the models given
  int cluster = -1;              // index into the segmentation's clusters
  double score = 0;              // verification: see core/frame_verification.h
  double rmse_m = 0;
  double model_support = 0;      // verification's precision: the model's surface the frame confirms
  double cluster_explained = 0;  // verification's recall: the cluster's points the model explains
  // Pixels of the cluster that are this object's: all of them, or what is left when other
  // objects were split off it (see RecognitionOptions::split_below_explained).
  int cluster_pixels = 0;
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
};

// Stable poses whose ups lie within 20 degrees of each other (linked through others), as one:
// a can's side is 40 poses of 2% each, and a search over single poses never tried a lying can.
struct StablePoseGroup {
  size_t likeliest = 0;  // the member pose with the highest probability
  double share = 0;      // the members' probabilities summed
};

// The groups of the poses given, largest share first. Quadratic in the poses (a ball has 1280):
// made once per model by a catalogue, not per frame.
std::vector<StablePoseGroup> GroupStablePoses(const std::vector<Eigen::Vector3d>& ups,
                                              const std::vector<double>& probabilities);

struct RecognitionModel {
  const ModelViews* views = nullptr;
  // The model's stable poses' up vectors (model frame). When given, each cluster's best
  // hypothesis is also tried set down in the nearest stable poses on the table plane (ICP
  // again); a physically consistent pose wins unless it explains the cluster clearly worse.
  std::vector<Eigen::Vector3d> stable_ups{};
  std::vector<double> stable_probabilities{};  // per stable pose, as stable_ups (may be empty)
  // GroupStablePoses of the two above; when not given, grouped in each frame that needs it.
  std::shared_ptr<const std::vector<StablePoseGroup>> stable_pose_groups{};
};

// A catalogue signature near a frame's: models[model].views->views[view].signatures[kind][signature].
struct Neighbour {
  int model, view, signature;
  double distance;  // L1 between the histograms
};

struct SignatureMatches {
  std::vector<Neighbour> nearest;  // the k nearest, nearest first
  // The `models_listed` models with the nearest views, each with its nearest view, nearest
  // first; only those within `model_distance_ratio` times the nearest distance of all.
  std::vector<Neighbour> nearest_of_model;
};

// For each of a frame's signatures (of descriptor `kind`), its k nearest catalogue signatures
// and nearest models, in one pass over the catalogue. Exact (ties in any order): the same
// answers as comparing every histogram, but a catalogue signature whose pooled distance
// already rules it out is skipped, and a distance is given up once it passes what could still
// count.
std::vector<SignatureMatches> MatchSignatures(const std::vector<const ViewSignature*>& mine,
                                              const std::vector<RecognitionModel>& models, int kind,
                                              size_t k, size_t models_listed, double model_distance_ratio);

// Where RecognizeClusters spent its time, in seconds.
struct RecognitionTimings {
  double describe_s = 0, match_s = 0, align_s = 0, verify_s = 0, set_down_s = 0, search_s = 0;
  int hypotheses = 0;  // ICP runs
};

// One hypothesis per recognised cluster, best score first. DEADLINE_EXCEEDED or CANCELLED
// when the options say so; INVALID_ARGUMENT when a model has no views.
absl::StatusOr<std::vector<ObjectHypothesis>> RecognizeClusters(
    const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
    const std::vector<RecognitionModel>& models, const RecognitionOptions& options,
    RecognitionTimings* timings = nullptr);

// The stable pose the recognised object rests in: the one whose up vector (model frame) is
// closest to the table normal seen from the object, if within `max_angle_deg`.
std::optional<int> MatchStablePose(const Eigen::Isometry3d& camera_from_object,
                                   const Eigen::Vector3f& table_normal_in_camera,
                                   const std::vector<Eigen::Vector3d>& stable_ups_in_model,
                                   double max_angle_deg = 15.0);

}  // namespace afford
