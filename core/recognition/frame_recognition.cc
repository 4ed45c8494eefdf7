#include "core/recognition/frame_recognition.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>
#include <limits>
#include <numeric>
#include <optional>
#include <utility>

#include "core/base/status_macros.h"
#include "core/base/stopwatch.h"
#include "core/recognition/coarse_alignment.h"
#include "core/recognition/convex_parts.h"
#include "core/recognition/frame_context.h"
#include "core/recognition/matching.h"
#include "core/recognition/parallel.h"
#include "core/recognition/pose_search.h"
#include "core/recognition/set_down.h"
#include "core/recognition/stacking.h"
#include "core/recognition/view_descriptors.h"
#include "core/stable_poses/pose_groups.h"

namespace afford {

void RecognitionTimings::Add(const RecognitionTimings& t) {
  describe_s += t.describe_s;
  match_s += t.match_s;
  align_s += t.align_s;
  verify_s += t.verify_s;
  set_down_s += t.set_down_s;
  search_s += t.search_s;
  hypotheses += t.hypotheses;
}

ConfidenceFeatures ConfidenceFeaturesOf(const ObjectHypothesis& h, double depth_noise_at_1m) {
  constexpr double kNoiseFloorM = 0.001;  // a noise-free frame (rendered) is not infinitely sure
  ConfidenceFeatures f;
  f.model_support = h.model_support;
  f.cluster_explained = h.cluster_explained;
  f.score_margin = h.score - h.runner_up_score;
  // The noise at the object's origin's distance from the camera (near its depth for objects
  // in front of the camera; the fitted coefficients are for this measure).
  const double distance = std::max(0.1, h.camera_from_object.translation().norm());
  const double noise_m = std::max(depth_noise_at_1m, kNoiseFloorM) * distance * distance;
  f.rmse_to_noise = h.rmse_m / std::hypot(noise_m, h.sampling_rmse_m);
  f.extents_mismatch = h.extents_mismatch;
  return f;
}

namespace recognition_internal {
namespace {

// The clusters' indices, most pixels first (ties in index order).
std::vector<size_t> LargestFirst(const std::vector<std::vector<int>>& clusters) {
  std::vector<size_t> order(clusters.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return clusters[a].size() > clusters[b].size(); });
  return order;
}

// One frame's recognition (RecognizeClusters). Clusters are recognised in rounds: a cluster
// that its object explains only in part (touching objects) is split, and the parts go to the
// next pass. Each pass has three stages, each over the threads: every cluster described;
// all their signatures matched against the catalogue in one pass; then per cluster
// roll-align, keep the best overlaps, ICP, verify, set down.
class FrameRecognition {
 public:
  FrameRecognition(const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
                   const std::vector<RecognitionModel>& models, const RecognitionOptions& options)
      : frame_(cloud, segmentation, models, options),
        pose_sizes_(frame_),
        threads_(std::max(1, options.threads)),
        per_thread_(threads_) {}

  // One hypothesis per recognised cluster or part, best score first.
  // `outcomes` (given) gets what became of each of the segmentation's clusters.
  absl::StatusOr<std::vector<ObjectHypothesis>> Run(std::vector<ClusterOutcome>* outcomes);
  void AddTimings(RecognitionTimings& out) const {
    for (const RecognitionTimings& t : per_thread_) out.Add(t);
  }

 private:
  // Per cluster of a round: its best hypothesis, whatever its score.
  using PassResult = std::vector<absl::StatusOr<std::optional<ObjectHypothesis>>>;
  // A cluster or part recognised, with the part it was split off (-1: a whole cluster). A
  // split is credited to the object it was split from only when the part split off is an
  // object too: a model explaining part of an unknown object (a mug on a box's face) is not
  // judged on that part alone.
  // A stack's lower object (StackingOptions) is recognised on the part of its cluster below
  // the height tried and judged on the whole cluster; it stands for the whole cluster's own
  // answer (`replaces`, -1 when there is none), and its parts count only with it.
  struct Piece {
    ObjectHypothesis h;
    int parent = -1;
    size_t pixels = 0;
    double explained = 0;             // pixels the object explains
    size_t taken_by_parts = 0;        // pixels of parts split off that were accepted as objects
    std::vector<int> cluster_pixels;  // ascending
    std::vector<int> taken_pixels;    // of the accepted parts
    bool stack_base = false;
    float top_m = 0;                  // a base: its model's top over the support, in its pose
    bool stack_without_step = false;  // a base cut by size (StackingOptions::by_size)
    int replaces = -1;
    bool convex_part = false;  // of its cluster's convex parts (or split off one)
  };
  // A cluster of a round tried as a stack's lower object, or split off one.
  struct StackTry {
    // kConvexPart: a convex part of a cluster no answer is likely right for, or split off one.
    enum class Role { kNone, kBase, kPart, kConvexPart } role = Role::kNone;
    float height_m = 0;         // a base: where it is cut
    bool without_step = false;  // a base: cut where a model ends, the outline showing no step
    int replaces = -1;          // a base: the whole cluster's piece
    std::vector<int> whole;     // a base: the whole cluster, ascending
  };

  // The clusters of a round, each with the segmentation's cluster it is (part of), the piece it
  // was split off (-1: none) and what it is tried as.
  struct Round {
    std::vector<std::vector<int>> clusters;
    std::vector<int> owners, parents;
    std::vector<StackTry> tries;
    void Add(std::vector<int> pixels, int owner, int parent, StackTry tried) {
      clusters.push_back(std::move(pixels));
      owners.push_back(owner);
      parents.push_back(parent);
      tries.push_back(std::move(tried));
    }
  };
  // One round's clusters as recognition works on them.
  struct Pass {
    const Round& round;
    std::vector<int> piece_of;  // per pixel: its cluster in this pass (when in the frame)
    std::vector<DescribedCluster> described;
    std::vector<SignatureMatches> matches;
  };
  // The pixels of a cluster farther than SplitOptions::unexplained_inliers from a model's
  // `seen` surface, and the highest of them over `support`.
  struct Unexplained {
    std::vector<int> pixels;
    float highest_m = std::numeric_limits<float>::lowest();
  };

  PassResult RecognizePass(const Round& round);
  float DistanceScaleOf(const std::vector<int>& pixels) const;
  Unexplained UnexplainedBy(std::vector<Eigen::Vector3f> seen, const std::vector<int>& pixels,
                            const TablePlane& support, float scale) const;
  // The parts of `unexplained` big enough, to the next round as split off piece `parent`.
  void SplitOff(const std::vector<int>& unexplained, int owner, int parent, StackTry::Role role,
                Round& next) const;
  // When no answer on the cluster `pixels` is likely right (`whole_piece`: its piece, -1 when
  // refused; `whole_confidence` its answer's, 0 when refused), its parts below the heights
  // where it may be a stack, to the next round.
  void TryAsStack(const std::vector<int>& pixels, int owner, int whole_piece,
                  double whole_confidence, Round& next) const;
  // The convex parts of the cluster `pixels`, which no answer is likely right for, that may be
  // objects of their own (SplitOptions::convex_parts); none when it does not fall apart.
  std::vector<std::vector<int>> ConvexPartsOf(const std::vector<int>& pixels, int owner) const;
  // The pieces answered (indices into `pieces`), their clusters' outcomes completed.
  std::vector<int> Decide(std::vector<Piece>& pieces, std::vector<ClusterOutcome>& outcome) const;
  // The scale by which an answer's model fits `pixels` best (FittedScale), the answer's own.
  double FittedScaleOf(const ObjectHypothesis& answer, const std::vector<int>& pixels) const;
  // One cluster of a pass as its recognition goes: its candidates through ICP and
  // verification and the best set down (FitCandidates); when unsure, searched in stable poses,
  // one model at a time on any thread (pose_search.h); then the search's finds taken in order
  // and the answer measured (Finish). A frame of one object keeps every thread busy so.
  struct ClusterWork {
    absl::Status status;
    std::optional<ClusterInFrame> cluster;  // none: nothing to recognise (no signatures)
    std::vector<Candidate> candidates;
    ObjectHypothesis best;
    // Each model's best fit on this cluster: the margin of the answer over the next model, and
    // the rivals an explanation lists.
    std::vector<RivalFit> best_of_model;
    std::vector<SearchedModel> searched;
    std::vector<absl::StatusOr<std::vector<Refined>>> finds;  // per searched model
  };
  void DescribeClusters(Pass& pass);
  void MatchClusters(Pass& pass);
  absl::Status FitCandidates(const Pass& pass, size_t c, ClusterWork& work,
                             RecognitionTimings& t) const;
  absl::StatusOr<std::optional<ObjectHypothesis>> Finish(const Pass& pass, size_t c,
                                                         ClusterWork& work,
                                                         RecognitionTimings& t) const;

  FrameContext frame_;
  PoseSizes pose_sizes_;
  const int threads_;
  std::vector<RecognitionTimings> per_thread_;
};

FrameRecognition::PassResult FrameRecognition::RecognizePass(const Round& round) {
  const std::vector<std::vector<int>>& clusters = round.clusters;
  Pass pass{round, {}, {}, {}};
  if (frame_.in_frame()) {
    pass.piece_of.assign(frame_.cloud().points.size(), -1);
    for (size_t c = 0; c < clusters.size(); ++c) {
      for (const int pixel : clusters[c]) pass.piece_of[pixel] = static_cast<int>(c);
    }
  }
  DescribeClusters(pass);
  if (absl::Status budget = frame_.CheckBudget(); !budget.ok())
    return PassResult(clusters.size(), budget);
  MatchClusters(pass);
  // Largest first: the threads take the next cluster (or model searched) as they finish, and a
  // large cluster taken last would leave the other thread idle (the work grows with the
  // cluster's points).
  const std::vector<size_t> order = LargestFirst(clusters);
  std::vector<ClusterWork> work(clusters.size());
  RunInParallel(clusters.size(), threads_, [&](size_t i, int thread) {
    const size_t c = order[i];
    work[c].status = FitCandidates(pass, c, work[c], per_thread_[thread]);
  });
  std::vector<std::pair<size_t, size_t>> searches;  // (cluster, its searched model)
  for (const size_t c : order) {
    for (size_t j = 0; j < work[c].searched.size(); ++j) searches.emplace_back(c, j);
  }
  RunInParallel(searches.size(), threads_, [&](size_t i, int thread) {
    const auto [c, j] = searches[i];
    const auto stage = std::chrono::steady_clock::now();
    work[c].finds[j] = SearchModel(frame_, *work[c].cluster, work[c].searched[j]);
    per_thread_[thread].search_s += SecondsSince(stage);
  });
  PassResult found(clusters.size(), std::optional<ObjectHypothesis>());
  RunInParallel(clusters.size(), threads_, [&](size_t i, int thread) {
    const size_t c = order[i];
    found[c] = Finish(pass, c, work[c], per_thread_[thread]);
  });
  return found;
}

void FrameRecognition::DescribeClusters(Pass& pass) {
  const RecognitionOptions& options = frame_.options();
  pass.described.resize(pass.round.clusters.size());
  const std::vector<size_t> order = LargestFirst(pass.round.clusters);
  RunInParallel(pass.round.clusters.size(), threads_, [&](size_t i, int thread) {
    const size_t c = order[i];
    const auto stage = std::chrono::steady_clock::now();
    std::vector<Eigen::Vector3f> points;
    for (int pixel : pass.round.clusters[c]) points.push_back(frame_.cloud().points[pixel]);
    DescribedCluster& d = pass.described[c];
    std::vector<Eigen::Vector3f> scene_points = DownsampleToVoxels(points, options.views.voxel_m);
    // Only the descriptor asked for: the cluster is described once per request.
    d.signatures =
        std::move(DescribeView(scene_points, options.views.voxel_m, options.views.normal_radius_m,
                               {options.matching.descriptor})[frame_.kind()]);
    float depth = 0;
    for (const Eigen::Vector3f& p : scene_points) depth += p.z();
    d.distance_scale = frame_.DistanceScale(depth / std::max<size_t>(scene_points.size(), 1));
    d.index = std::make_unique<NearestPoints>(std::move(scene_points));
    per_thread_[thread].describe_s += SecondsSince(stage);
  });
}

void FrameRecognition::MatchClusters(Pass& pass) {
  const MatchingOptions& matching = frame_.options().matching;
  const auto stage = std::chrono::steady_clock::now();
  std::vector<const ViewSignature*> all_signatures;
  for (DescribedCluster& d : pass.described) {
    d.first_match = all_signatures.size();
    for (const ViewSignature& signature : d.signatures) all_signatures.push_back(&signature);
  }
  pass.matches.resize(all_signatures.size());
  // Each thread matches a share of the signatures, reading the catalogue once.
  const size_t share = (all_signatures.size() + threads_ - 1) / threads_;
  RunInParallel(static_cast<size_t>(threads_), threads_, [&](size_t part, int) {
    const size_t begin = std::min(all_signatures.size(), part * share);
    const size_t end = std::min(all_signatures.size(), begin + share);
    if (begin == end) return;
    std::vector<SignatureMatches> found = MatchSignatures(
        {all_signatures.begin() + begin, all_signatures.begin() + end}, frame_.models(),
        frame_.kind(), static_cast<size_t>(std::max(matching.k_neighbours, 1)),
        static_cast<size_t>(std::max(matching.k_neighbours, 1) +
                            std::max(matching.max_other_models, 0)),
        matching.max_other_models > 0 ? matching.other_model_distance_ratio : 0.0);
    std::move(found.begin(), found.end(), pass.matches.begin() + begin);
  });
  per_thread_[0].match_s += SecondsSince(stage);
}

absl::Status FrameRecognition::FitCandidates(const Pass& pass, size_t c, ClusterWork& work,
                                             RecognitionTimings& t) const {
  const RecognitionOptions& options = frame_.options();
  RETURN_IF_ERROR(frame_.CheckBudget());
  const DescribedCluster& d = pass.described[c];
  if (d.signatures.empty()) return absl::OkStatus();
  const ClusterInFrame& cluster = work.cluster.emplace(ClusterInFrame::Of(
      *d.index, frame_.segmentation().SupportOf(pass.round.owners[c]),
      OwnPixels{frame_.in_frame() ? &pass.piece_of : nullptr, static_cast<int>(c)},
      d.distance_scale));
  auto stage = std::chrono::steady_clock::now();
  work.candidates = RankCandidates(frame_, d, pass.matches);
  const std::vector<Candidate>& candidates = work.candidates;
  t.match_s += SecondsSince(stage);

  ObjectHypothesis& best = work.best;
  const Candidate* best_candidate = nullptr;
  Eigen::Isometry3f best_camera_from_view = Eigen::Isometry3f::Identity();
  std::vector<RivalFit>& best_of_model = work.best_of_model;
  best_of_model.resize(frame_.models().size());
  IcpOptions icp;
  icp.iterations = options.refinement.icp_iterations;
  icp.max_distance_m = options.refinement.icp_max_distance_m * d.distance_scale;
  auto try_candidate = [&](const Candidate& candidate) {
    ++t.hypotheses;
    const ModelView& view = frame_.models()[candidate.model].views->views[candidate.view];
    const std::optional<Refined> r =
        frame_.RefineAndVerify(candidate.model, cluster, view, candidate.camera_from_view, icp,
                               IcpSource::kSubsampled, {}, &t);
    if (r && r->verification.score > best_of_model[candidate.model].score) {
      best_of_model[candidate.model] = {candidate.model, r->verification.score,
                                        r->verification.precision, r->verification.recall};
    }
    if (r && r->verification.score > best.score) {
      TakeVerification(r->verification, best);
      best.model = candidate.model;
      best.cluster = static_cast<int>(c);
      best.camera_from_object = r->camera_from_object;
      best_candidate = &candidate;
      best_camera_from_view = r->camera_from_view;
    }
  };
  const size_t first_round =
      std::min<size_t>(options.candidates.max_icp_hypotheses, candidates.size());
  for (size_t i = 0; i < first_round; ++i) {
    RETURN_IF_ERROR(frame_.CheckBudget());
    try_candidate(candidates[i]);
  }
  // A second try for the leading model: its next views by overlap (in the first try most
  // models had one try, and one view's coarse pose can be wrong: a mug's handle).
  if (best.model >= 0) {
    const int leader = best.model;
    int extra = 0;
    for (size_t i = first_round;
         i < candidates.size() && extra < options.candidates.leader_hypotheses; ++i) {
      if (candidates[i].model != leader) continue;
      RETURN_IF_ERROR(frame_.CheckBudget());
      try_candidate(candidates[i]);
      ++extra;
    }
  }
  stage = std::chrono::steady_clock::now();
  if (best_candidate != nullptr && !frame_.models()[best.model].stable_ups.empty()) {
    RETURN_IF_ERROR(SetDown(frame_, cluster, best_candidate->view, best_camera_from_view, best));
  }
  t.set_down_s += SecondsSince(stage);
  // A convex part is not searched: its cluster was, whole.
  const bool convex_part = pass.round.tries[c].role == StackTry::Role::kConvexPart;
  if (best.score < options.search.below_score && options.search.turns > 0 && !convex_part) {
    stage = std::chrono::steady_clock::now();
    work.searched = ModelsToSearch(frame_, pose_sizes_, cluster, candidates);
    work.finds.resize(work.searched.size(), std::vector<Refined>());
    t.search_s += SecondsSince(stage);
  }
  return absl::OkStatus();
}

absl::StatusOr<std::optional<ObjectHypothesis>> FrameRecognition::Finish(
    const Pass& pass, size_t c, ClusterWork& work, RecognitionTimings& t) const {
  RETURN_IF_ERROR(work.status);
  if (!work.cluster) return std::optional<ObjectHypothesis>();
  const ClusterInFrame& cluster = *work.cluster;
  const DescribedCluster& d = pass.described[c];
  ObjectHypothesis& best = work.best;
  for (size_t j = 0; j < work.searched.size(); ++j) {
    RETURN_IF_ERROR(work.finds[j].status());
    TakeSearchFinds(frame_, work.searched[j].model, *work.finds[j], best);
  }
  if (!work.searched.empty() && best.model >= 0) best.cluster = static_cast<int>(c);
  if (best.model < 0) return std::optional<ObjectHypothesis>();
  for (const RivalFit& fit : work.best_of_model) {
    if (fit.model >= 0 && fit.model != best.model) best.rivals.push_back(fit);
  }
  const size_t rivals = std::min<size_t>(best.rivals.size(), kMaxRivals);
  std::partial_sort(best.rivals.begin(), best.rivals.begin() + rivals, best.rivals.end(),
                    [](const RivalFit& a, const RivalFit& b) { return a.score > b.score; });
  best.rivals.resize(rivals);
  best.runner_up_score = best.rivals.empty() ? 0 : best.rivals[0].score;
  best.sampling_rmse_m = frame_.models()[best.model].views->spacing_m / std::sqrt(6.0);
  if (frame_.in_frame()) {  // as its verification would have measured it
    const auto stage = std::chrono::steady_clock::now();
    const std::vector<Eigen::Vector3f> seen =
        frame_.SeenSurface(best.model, best.camera_from_object);
    const FrameVerificationOptions check = frame_.CheckFor(best.model, cluster);
    best.rmse_m = ExplainedRmse(*d.index, seen, check);
    best.extents_mismatch = ExtentsMismatch(
        d.index->points(), UnoccludedInFrame(frame_.cloud(), seen, check), cluster.support.normal);
    t.verify_s += SecondsSince(stage);
  }
  return std::optional<ObjectHypothesis>(std::move(best));
}

double FrameRecognition::FittedScaleOf(const ObjectHypothesis& answer,
                                       const std::vector<int>& pixels) const {
  if (!frame_.in_frame() || pixels.empty()) return 1;
  std::vector<Eigen::Vector3f> points;
  points.reserve(pixels.size());
  for (const int pixel : pixels) points.push_back(frame_.cloud().points[pixel]);
  return FittedScale(DownsampleToVoxels(points, frame_.options().views.voxel_m),
                     frame_.SeenSurface(answer.model, answer.camera_from_object),
                     static_cast<float>(kFittedScaleReachAt1mM * DistanceScaleOf(pixels)));
}

float FrameRecognition::DistanceScaleOf(const std::vector<int>& pixels) const {
  double depth = 0;
  for (const int pixel : pixels) depth += frame_.cloud().points[pixel].z();
  return frame_.DistanceScale(static_cast<float>(depth / std::max<size_t>(pixels.size(), 1)));
}

FrameRecognition::Unexplained FrameRecognition::UnexplainedBy(std::vector<Eigen::Vector3f> seen,
                                                              const std::vector<int>& pixels,
                                                              const TablePlane& support,
                                                              float scale) const {
  const SplitOptions& split = frame_.options().split;
  const NearestPoints surface(std::move(seen));
  const float limit = static_cast<float>(split.unexplained_inliers *
                                         frame_.options().acceptance.inlier_distance_m * scale);
  Unexplained out;
  for (const int pixel : pixels) {
    const Eigen::Vector3f& p = frame_.cloud().points[pixel];
    if (surface.AnyWithin(p, limit * limit)) continue;
    out.pixels.push_back(pixel);
    out.highest_m = std::max(out.highest_m, support.SignedDistance(p));
  }
  return out;
}

void FrameRecognition::SplitOff(const std::vector<int>& unexplained, int owner, int parent,
                                StackTry::Role role, Round& next) const {
  const SplitOptions& split = frame_.options().split;
  for (std::vector<int>& part : ClusterPixels(
           frame_.cloud(), unexplained, static_cast<float>(split.tolerance_m), split.min_pixels)) {
    StackTry tried;
    tried.role = role;
    next.Add(std::move(part), owner, parent, std::move(tried));
  }
}

void FrameRecognition::TryAsStack(const std::vector<int>& pixels, int owner, int whole_piece,
                                  double whole_confidence, Round& next) const {
  const StackingOptions& stacking = frame_.options().stacking;
  // The lower object and what stands on it take two more rounds.
  if (whole_confidence >= stacking.below_confidence || frame_.options().split.max_passes < 2)
    return;
  const TablePlane& support = frame_.segmentation().SupportOf(static_cast<size_t>(owner));
  const float scale = DistanceScaleOf(pixels);
  const double noise = scale * frame_.options().acceptance.inlier_distance_m;
  std::optional<float> height = StackingHeight(frame_.cloud(), pixels, support, scale, stacking);
  const bool without_step = !height;
  if (!height && stacking.by_size) {
    std::vector<Eigen::Vector3f> points;
    points.reserve(pixels.size());
    for (const int pixel : pixels) points.push_back(frame_.cloud().points[pixel]);
    height = StackingHeightBySize(points, support, pose_sizes_, scale, noise, stacking);
  }
  if (!height) return;
  std::vector<int> lower;
  std::vector<Eigen::Vector3f> lower_points, upper_points;
  for (const int pixel : pixels) {
    const Eigen::Vector3f& p = frame_.cloud().points[pixel];
    if (support.SignedDistance(p) < *height) {
      lower.push_back(pixel);
      lower_points.push_back(p);
    } else {
      upper_points.push_back(p);
    }
  }
  // Both parts must be objects for the pair to stand: each as high as some model standing on
  // what is below it, with a footprint that holds the part's.
  TablePlane cut = support;
  cut.offset_m -= *height;
  if (static_cast<int>(lower.size()) < frame_.options().split.min_pixels ||
      ModelsOfSize(pose_sizes_, SizeOnSupport(lower_points, support), noise, 1).empty() ||
      ModelsOfSize(pose_sizes_, SizeOnSupport(upper_points, cut), noise, 1).empty())
    return;
  StackTry tried;
  tried.role = StackTry::Role::kBase;
  tried.height_m = *height;
  tried.without_step = without_step;
  tried.replaces = whole_piece;
  tried.whole = pixels;
  std::sort(tried.whole.begin(), tried.whole.end());
  next.Add(std::move(lower), owner, -1, std::move(tried));
}

std::vector<std::vector<int>> FrameRecognition::ConvexPartsOf(const std::vector<int>& pixels,
                                                              int owner) const {
  const SplitOptions& split = frame_.options().split;
  if (!split.convex_parts || split.max_passes < 1) return {};
  ConvexPartsOptions options;
  const float scale = DistanceScaleOf(pixels);
  options.seed_m = split.convex_patch_m * scale;
  options.voxel_m = options.seed_m / 3;
  options.concavity_tolerance_deg = split.convex_tolerance_deg;
  options.min_pixels = split.min_pixels;
  std::vector<std::vector<int>> parts = ConvexParts(frame_.cloud(), pixels, options);
  if (parts.size() < 2) return {};
  // Only a part some model stands as high as and covers may be an object of its own.
  const TablePlane& support = frame_.segmentation().SupportOf(static_cast<size_t>(owner));
  const double noise = scale * frame_.options().acceptance.inlier_distance_m;
  std::vector<std::vector<int>> objects;
  for (std::vector<int>& part : parts) {
    std::vector<Eigen::Vector3f> points;
    points.reserve(part.size());
    for (const int pixel : part) points.push_back(frame_.cloud().points[pixel]);
    if (!ModelsOfSize(pose_sizes_, SizeOnSupport(points, support), noise, 1).empty())
      objects.push_back(std::move(part));
  }
  return objects;
}

// Parts come after what they were split from: decided last first, each object is judged on
// its cluster less the parts accepted as objects.
std::vector<int> FrameRecognition::Decide(std::vector<Piece>& pieces,
                                          std::vector<ClusterOutcome>& outcome) const {
  const AcceptanceOptions& acceptance = frame_.options().acceptance;
  std::vector<bool> accepted(pieces.size(), false);
  for (size_t i = pieces.size(); i-- > 0;) {
    Piece& piece = pieces[i];
    ObjectHypothesis& h = piece.h;
    if (piece.taken_by_parts > 0 || piece.stack_base) {
      const size_t own = piece.pixels - piece.taken_by_parts;
      h.cluster_explained = std::min(1.0, piece.explained / static_cast<double>(own));
      h.score = FScore(h.model_support, h.cluster_explained);
      // And its size against the model's on what is its own, not on the parts' too.
      if (frame_.in_frame()) {
        std::sort(piece.taken_pixels.begin(), piece.taken_pixels.end());
        std::vector<int> own_pixels;
        std::set_difference(piece.cluster_pixels.begin(), piece.cluster_pixels.end(),
                            piece.taken_pixels.begin(), piece.taken_pixels.end(),
                            std::back_inserter(own_pixels));
        std::vector<Eigen::Vector3f> points;
        for (const int pixel : own_pixels) points.push_back(frame_.cloud().points[pixel]);
        h.extents_mismatch = ExtentsMismatch(
            points,
            UnoccludedInFrame(frame_.cloud(), frame_.SeenSurface(h.model, h.camera_from_object),
                              frame_.frame_check()),
            frame_.segmentation().SupportOf(h.cluster).normal);
      }
    }
    h.cluster_pixels = static_cast<int>(piece.pixels - piece.taken_by_parts);
    if (h.score < acceptance.min_score || h.cluster_explained < acceptance.min_cluster_explained) {
      ClusterOutcome& cluster_outcome = outcome[h.cluster];
      if (cluster_outcome.best_piece == static_cast<int>(i)) {
        cluster_outcome.refusal = h.cluster_explained < acceptance.min_cluster_explained
                                      ? Refusal::kExplainsTooLittle
                                      : Refusal::kLowScore;
      }
      continue;
    }
    if (piece.parent >= 0) {
      Piece& parent = pieces[piece.parent];
      parent.taken_by_parts += piece.pixels;
      parent.taken_pixels.insert(parent.taken_pixels.end(), piece.cluster_pixels.begin(),
                                 piece.cluster_pixels.end());
    }
    accepted[i] = true;
  }
  // A stack stands for its cluster's own answer when its lower object is likely right, and
  // likelier than that answer, and what stands on it is likely an object of a model's shape:
  // as likely right as its fit would be were no other model as close (a catalogue glass fits
  // a soup can as well, which says nothing against a can standing there). Else its parts go
  // with it (a pot's lid and body are no stack). Cut where no step shows, the stack has only
  // its objects' evidence (any tall cylinder is two shorter ones): what stands on the lower
  // one must be likely right itself.
  const double noise = frame_.segmentation().depth_noise_at_1m;
  const double likely = frame_.options().stacking.below_confidence;
  auto confidence = [&](int i) {
    return Confidence(DecisionConfidenceModel(), ConfidenceFeaturesOf(pieces[i].h, noise));
  };
  auto fit_confidence = [&](int i) {
    ConfidenceFeatures f = ConfidenceFeaturesOf(pieces[i].h, noise);
    f.score_margin = pieces[i].h.score;
    return Confidence(DecisionConfidenceModel(), f);
  };
  std::vector<int> parts_likely(pieces.size(), 0), parts_unlikely(pieces.size(), 0);
  for (size_t i = 0; i < pieces.size(); ++i) {
    const int parent = pieces[i].parent;
    if (!accepted[i] || parent < 0 || !pieces[parent].stack_base) continue;
    const int at = static_cast<int>(i);
    const double part = pieces[parent].stack_without_step ? confidence(at) : fit_confidence(at);
    ++(part >= likely ? parts_likely : parts_unlikely)[parent];
  }
  std::vector<bool> dropped(pieces.size(), false);
  for (size_t i = 0; i < pieces.size(); ++i) {
    const Piece& piece = pieces[i];
    if (!piece.stack_base) continue;
    const int at = static_cast<int>(i), whole = piece.replaces;
    const bool stands = accepted[i] && parts_likely[i] > 0 && parts_unlikely[i] == 0 &&
                        confidence(at) >= likely &&
                        (whole < 0 || !accepted[whole] || confidence(at) > confidence(whole));
    if (!stands) {
      dropped[i] = true;
    } else if (whole >= 0) {
      dropped[whole] = true;
    }
  }
  // A cluster cut into its convex parts has two explanations: its answers as a whole (with
  // what they split off) and its parts' answers. A stack that stands is the whole's: a convex
  // part must rest on the support, so what stands on another object is no part of its own.
  // Else the likelier stands: the one whose answers' pixels, each weighed by its confidence,
  // are more.
  std::vector<double> as_whole(outcome.size(), 0), in_parts(outcome.size(), 0);
  std::vector<bool> stacked(outcome.size(), false);
  for (size_t i = 0; i < pieces.size(); ++i) {
    if (!accepted[i] || dropped[i]) continue;
    const int cluster = pieces[i].h.cluster;
    const double weight = confidence(static_cast<int>(i)) * pieces[i].h.cluster_pixels;
    (pieces[i].convex_part ? in_parts : as_whole)[cluster] += weight;
    if (pieces[i].stack_base) stacked[cluster] = true;
  }
  for (size_t i = 0; i < pieces.size(); ++i) {
    const int cluster = pieces[i].h.cluster;
    const bool parts_win = !stacked[cluster] && in_parts[cluster] > as_whole[cluster];
    if (pieces[i].convex_part != parts_win) dropped[i] = true;
  }
  // What was split off a piece dropped goes with it (parts come after what they were split
  // from, and a stack's lower object after the whole cluster's parts).
  for (size_t i = 0; i < pieces.size(); ++i) {
    if (pieces[i].parent >= 0 && dropped[pieces[i].parent]) dropped[i] = true;
  }
  std::vector<int> out;
  for (size_t i = 0; i < pieces.size(); ++i) {
    if (accepted[i] && !dropped[i]) out.push_back(static_cast<int>(i));
  }
  return out;
}

// Touching objects make one cluster, which the first object found explains only in part. When
// the frame supports that object well, the cluster's points it does not explain are clustered
// again and each part big enough is recognised in the next pass; the first object is then
// judged on what is left of the cluster for it. A cluster no answer is likely right for is
// tried as a stack too (StackingOptions).
absl::StatusOr<std::vector<ObjectHypothesis>> FrameRecognition::Run(
    std::vector<ClusterOutcome>* outcomes) {
  const AcceptanceOptions& acceptance = frame_.options().acceptance;
  const SplitOptions& split = frame_.options().split;
  std::vector<Piece> pieces;
  // Each part split off a piece, and the piece it became (-1: none).
  struct SplitPart {
    std::vector<int> pixels;
    int owner = -1, parent = -1, piece = -1;
  };
  std::vector<SplitPart> split_parts;
  Round round;
  for (size_t c = 0; c < frame_.segmentation().clusters.size(); ++c) {
    round.Add(frame_.segmentation().clusters[c], static_cast<int>(c), -1, {});
  }
  const std::vector<std::vector<int>>& pending = round.clusters;
  std::vector<ClusterOutcome> outcome(pending.size());
  // Convex parts are recognised in a round of their own, after the others: in a round with a
  // stack's lower object they would take its pixels from it.
  Round convex_parts;
  for (int pass = 0; !pending.empty(); ++pass) {
    PassResult found = RecognizePass(round);
    Round next;
    std::vector<int> piece_of_entry(pending.size(), -1);
    for (size_t c = 0; c < pending.size(); ++c) {
      if (!found[c].ok()) return found[c].status();
      if (!found[c]->has_value()) continue;
      const StackTry& tried = round.tries[c];
      Piece piece;
      piece.h = **found[c];
      piece.h.cluster = round.owners[c];
      ClusterOutcome& cluster_outcome = outcome[round.owners[c]];
      // Whether this piece is its cluster's best so far: then a refusal of it is the cluster's.
      // A stack tried is the cluster's only once its lower object is accepted.
      const bool best =
          (tried.role == StackTry::Role::kNone || tried.role == StackTry::Role::kConvexPart) &&
          (!cluster_outcome.best_tried || piece.h.score > cluster_outcome.best_tried->score);
      if (best) {
        cluster_outcome.best_tried = piece.h;
        cluster_outcome.best_piece = static_cast<int>(pieces.size());  // if it is kept
      }
      auto refuse = [&](Refusal why) {
        if (best) {
          cluster_outcome.refusal = why;
          cluster_outcome.best_piece = -1;
        }
      };
      piece.parent = round.parents[c];
      piece.convex_part = tried.role == StackTry::Role::kConvexPart;
      piece.pixels = pending[c].size();
      piece.explained = piece.h.cluster_explained * static_cast<double>(piece.pixels);
      const ObjectHypothesis& h = piece.h;
      const float scale = DistanceScaleOf(pending[c]);
      if (h.model_support < acceptance.min_model_support) {
        refuse(Refusal::kContradicted);
        continue;
      }
      const TablePlane& support = frame_.segmentation().SupportOf(h.cluster);
      const float resting = static_cast<float>(split.resting_m) * scale;
      // A stack's lower object rests and reaches up to where it was cut; the whole cluster is
      // split by it.
      if (tried.role == StackTry::Role::kBase) {
        const auto [low, high] = frame_.HeightsOver(support, h.model, h.camera_from_object);
        if (std::abs(low) > resting || std::abs(high - tried.height_m) > resting) continue;
        std::vector<Eigen::Vector3f> seen = frame_.SeenSurface(h.model, h.camera_from_object);
        if (!frame_.SeenWhole(seen)) continue;
        const Unexplained rest = UnexplainedBy(std::move(seen), tried.whole, support, scale);
        piece.stack_base = true;
        piece.top_m = high;
        piece.stack_without_step = tried.without_step;
        piece.replaces = tried.replaces;
        piece.pixels = tried.whole.size();
        piece.explained = static_cast<double>(piece.pixels - rest.pixels.size());
        piece.cluster_pixels = tried.whole;
        SplitOff(rest.pixels, round.owners[c], static_cast<int>(pieces.size()),
                 StackTry::Role::kPart, next);
        piece_of_entry[c] = static_cast<int>(pieces.size());
        pieces.push_back(std::move(piece));
        continue;
      }
      const bool wants_split =
          h.cluster_explained < split.below_explained && pass < split.max_passes;
      const float lowest = frame_.LowestOver(support, h.model, h.camera_from_object);
      if (lowest < -acceptance.max_sink_m * scale) {
        refuse(Refusal::kSinks);
        continue;
      }
      // Only objects that rest are split off a cluster or out of one: on the table, or, split
      // off, on the object they were split from, or, found first, on what they leave
      // unexplained (a mug on a can: the can is split off below it). Otherwise a small model
      // tiles a large unknown object (mugs along a box), and pieces of furniture far beyond
      // the table are explained part by part.
      std::vector<Eigen::Vector3f> seen;  // the model's surface seen from the camera
      bool rests = false, may_top_a_stack = false;
      if (pass > 0 || wants_split) {
        rests = std::abs(lowest) <= resting;
        if (!rests && piece.parent >= 0) {
          const ObjectHypothesis& below = pieces[piece.parent].h;
          const float top =
              frame_.HeightsOver(support, below.model, below.camera_from_object).second;
          rests = std::abs(lowest - top) <= resting;
        }
        may_top_a_stack = !rests && pass == 0 && wants_split && lowest > resting;
        if (rests || may_top_a_stack) {
          seen = frame_.SeenSurface(h.model, h.camera_from_object);
          if (!frame_.SeenWhole(seen)) rests = may_top_a_stack = false;
        }
      }
      if (pass > 0 && !rests) {
        refuse(Refusal::kPartNotResting);
        continue;
      }
      // A convex part is an object resting on the support by itself: in one of its model's
      // stable poses.
      const std::vector<Eigen::Vector3d>& ups = frame_.models()[h.model].stable_ups;
      if (piece.convex_part && !ups.empty() &&
          !MatchStablePose(h.camera_from_object, support.normal, ups)) {
        refuse(Refusal::kPartNotResting);
        continue;
      }
      if (wants_split && (rests || may_top_a_stack)) {
        const Unexplained rest = UnexplainedBy(std::move(seen), pending[c], support, scale);
        // On top of a stack, it stands where what it leaves unexplained ends.
        const bool splits = !may_top_a_stack || std::abs(rest.highest_m - lowest) <= resting;
        if (splits) {
          piece.explained = static_cast<double>(piece.pixels - rest.pixels.size());
          SplitOff(rest.pixels, round.owners[c], static_cast<int>(pieces.size()), tried.role, next);
        }
      }
      piece.cluster_pixels = pending[c];
      piece_of_entry[c] = static_cast<int>(pieces.size());
      pieces.push_back(std::move(piece));
    }
    if (pass == 0) {
      const double noise_at_1m = frame_.segmentation().depth_noise_at_1m;
      std::vector<size_t> unsure;  // the clusters to cut into convex parts, over the threads
      for (size_t c = 0; c < pending.size(); ++c) {
        const int whole = piece_of_entry[c];
        const double whole_confidence =
            whole < 0 ? 0
                      : Confidence(DecisionConfidenceModel(),
                                   ConfidenceFeaturesOf(pieces[whole].h, noise_at_1m));
        TryAsStack(pending[c], round.owners[c], whole, whole_confidence, next);
        if (whole_confidence < frame_.options().stacking.below_confidence) unsure.push_back(c);
      }
      std::vector<std::vector<std::vector<int>>> parts(unsure.size());
      RunInParallel(unsure.size(), threads_, [&](size_t i, int) {
        parts[i] = ConvexPartsOf(pending[unsure[i]], round.owners[unsure[i]]);
      });
      for (size_t i = 0; i < unsure.size(); ++i) {
        for (std::vector<int>& part : parts[i]) {
          StackTry tried;
          tried.role = StackTry::Role::kConvexPart;
          convex_parts.Add(std::move(part), round.owners[unsure[i]], -1, std::move(tried));
        }
      }
    }
    for (size_t c = 0; c < pending.size(); ++c) {
      if (round.parents[c] >= 0)
        split_parts.push_back({pending[c], round.owners[c], round.parents[c], piece_of_entry[c]});
    }
    round = std::move(next);
    if (round.clusters.empty()) std::swap(round, convex_parts);
  }
  const std::vector<int> answered = Decide(pieces, outcome);
  std::vector<bool> is_answer(pieces.size(), false);
  std::vector<bool> in_parts(outcome.size(), false);  // a cluster answered by its convex parts
  std::vector<ObjectHypothesis> out;
  for (const int i : answered) {
    is_answer[i] = true;
    Piece& piece = pieces[i];
    if (piece.convex_part) in_parts[piece.h.cluster] = true;
    std::vector<int> own = piece.cluster_pixels, taken = piece.taken_pixels;
    std::sort(own.begin(), own.end());
    std::sort(taken.begin(), taken.end());
    std::set_difference(own.begin(), own.end(), taken.begin(), taken.end(),
                        std::back_inserter(piece.h.pixels));
    // Its size on its own pixels, less the parts split off it that no model explains either
    // (objects beside or on it), and for a stack's lower object less what reaches above its
    // model's top (the foot of the object on it, near enough to its top to count as its own).
    std::vector<int> split_off;
    for (const SplitPart& part : split_parts)
      if (part.parent == i)
        split_off.insert(split_off.end(), part.pixels.begin(), part.pixels.end());
    std::sort(split_off.begin(), split_off.end());
    std::vector<int> measured;
    std::set_difference(piece.h.pixels.begin(), piece.h.pixels.end(), split_off.begin(),
                        split_off.end(), std::back_inserter(measured));
    if (piece.stack_base) {
      const TablePlane& support = frame_.segmentation().SupportOf(piece.h.cluster);
      measured.erase(std::remove_if(measured.begin(), measured.end(),
                                    [&](int pixel) {
                                      return support.SignedDistance(frame_.cloud().points[pixel]) >
                                             piece.top_m;
                                    }),
                     measured.end());
    }
    piece.h.fitted_scale = FittedScaleOf(piece.h, measured);
    out.push_back(std::move(piece.h));
  }
  // What an answer left unexplained and no answer stands on is an object no model explains.
  // Where a cluster's convex parts are its answers, that is what of the cluster no answer
  // covers: the parts refused, the ones no model's size allowed, the strips between parts.
  for (SplitPart& part : split_parts) {
    if (in_parts[part.owner]) continue;
    if (is_answer[part.parent] && (part.piece < 0 || !is_answer[part.piece])) {
      std::sort(part.pixels.begin(), part.pixels.end());
      outcome[part.owner].unexplained_parts.push_back(std::move(part.pixels));
    }
  }
  for (size_t cluster = 0; cluster < outcome.size(); ++cluster) {
    if (!in_parts[cluster]) continue;
    std::vector<int> covered, rest;
    for (const ObjectHypothesis& h : out) {
      if (h.cluster == static_cast<int>(cluster))
        covered.insert(covered.end(), h.pixels.begin(), h.pixels.end());
    }
    std::vector<int> whole = frame_.segmentation().clusters[cluster];
    std::sort(whole.begin(), whole.end());
    std::sort(covered.begin(), covered.end());
    std::set_difference(whole.begin(), whole.end(), covered.begin(), covered.end(),
                        std::back_inserter(rest));
    for (std::vector<int>& part : ClusterPixels(
             frame_.cloud(), rest, static_cast<float>(split.tolerance_m), split.min_pixels)) {
      std::sort(part.begin(), part.end());
      outcome[cluster].unexplained_parts.push_back(std::move(part));
    }
  }
  std::sort(out.begin(), out.end(),
            [](const ObjectHypothesis& a, const ObjectHypothesis& b) { return a.score > b.score; });
  for (const ObjectHypothesis& h : out) outcome[h.cluster].answered = true;
  if (outcomes != nullptr) *outcomes = std::move(outcome);
  return out;
}

}  // namespace
}  // namespace recognition_internal

absl::StatusOr<std::vector<ObjectHypothesis>> RecognizeClusters(
    const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
    const std::vector<RecognitionModel>& models, const RecognitionOptions& options,
    RecognitionTimings* timings, std::vector<ClusterOutcome>* outcomes) {
  for (const RecognitionModel& m : models) {
    if (m.views == nullptr || m.views->views.empty()) {
      return absl::InvalidArgumentError("a model given for recognition has no rendered views");
    }
  }
  recognition_internal::FrameRecognition recognition(cloud, segmentation, models, options);
  absl::StatusOr<std::vector<ObjectHypothesis>> found = recognition.Run(outcomes);
  if (timings != nullptr) recognition.AddTimings(*timings);
  return found;
}

}  // namespace afford
