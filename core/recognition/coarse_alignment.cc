#include "core/recognition/coarse_alignment.h"

#include <pcl/common/fft/kiss_fft.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "core/recognition/icp.h"

namespace afford::recognition_internal {
namespace {

// The camera roll histogram (CRH) alignment of Aldoma et al., as PCL's CRHAlignment computes
// it (same arithmetic, same peaks), without its leak: PCL 1.13 allocates an FFT plan and two
// buffers per call and frees none (about 1 MB per recognised frame).
constexpr int kRollBins = 90;
constexpr int kPaddedBins = 180;  // the inverse transform's length: 2 degrees per bin

// Roll angles (degrees) at which the two histograms correlate: the highest peaks of their
// phase correlation, at least 0.8 of the highest, 5 bins apart, at most 5, from the top 20%.
// The histograms hold the real FFT of each roll histogram (r0, r1, i1, r2, i2, ...).
std::vector<float> RollPeaks(const std::array<float, kRollBins>& input,
                             const std::array<float, kRollBins>& target) {
  std::array<float, kRollBins> conjugate = input;
  for (int i = 2; i < kRollBins; i += 2) conjugate[i] = -conjugate[i];
  std::vector<kiss_fft_cpx> product(kPaddedBins, kiss_fft_cpx{0.f, 0.f});
  int k = 0;
  product[k].r = conjugate[0] * target[0];
  ++k;
  for (int i = 1; i < kRollBins - 1; i += 2, ++k) {
    const float a = conjugate[i], b = conjugate[i + 1], c = target[i], d = target[i + 1];
    product[k].r = a * c - b * d;
    product[k].i = b * c + a * d;
    const float magnitude = std::sqrt(product[k].r * product[k].r + product[k].i * product[k].i);
    product[k].r /= magnitude;
    product[k].i /= magnitude;
  }
  // PCL stores the last coefficient at the histogram's last index, not after the others;
  // kept, so that the peaks are PCL's.
  product[kRollBins - 1].r = conjugate[kRollBins - 1] * target[kRollBins - 1];

  std::vector<kiss_fft_cpx> correlation(kPaddedBins);
  const kiss_fft_cfg plan = kiss_fft_alloc(kPaddedBins, 1, nullptr, nullptr);
  kiss_fft(plan, product.data(), correlation.data());
  kiss_fft_free(plan);

  std::vector<std::pair<float, int>> scored(kPaddedBins);
  for (int i = 0; i < kPaddedBins; ++i) scored[i] = {correlation[i].r, i};
  std::sort(scored.begin(), scored.end(),
            [](const std::pair<float, int>& a, const std::pair<float, int>& b) {
              return a.first > b.first;
            });
  constexpr int kMaxPeaks = 5, kPeakDistance = 5;
  constexpr float kQuantile = 0.2f, kAcceptShare = 0.8f;
  std::vector<int> taken;
  std::vector<float> peaks;
  for (int i = 0; i < static_cast<int>(kQuantile * static_cast<float>(kPaddedBins)) &&
                  static_cast<int>(peaks.size()) < kMaxPeaks;
       ++i) {
    if (!(scored[i].first >= scored[0].first * kAcceptShare)) continue;
    bool apart = true;
    for (int t : taken) {
      apart &= std::abs(t - scored[i].second) > kPeakDistance &&
               std::abs(t - (scored[i].second - kPaddedBins)) > kPeakDistance;
    }
    if (!apart) continue;
    taken.push_back(scored[i].second);
    peaks.push_back(static_cast<float>(scored[i].second * (360 / kPaddedBins)));
  }
  return peaks;
}

// The rotation taking the direction of `centroid` to the optical axis.
Eigen::Affine3f ToOpticalAxis(const Eigen::Vector3f& centroid) {
  const Eigen::Vector3f direction = -centroid.normalized();
  Eigen::Vector3f axis = direction.cross(Eigen::Vector3f::UnitZ());
  const double rotation = -std::asin(axis.norm());
  axis.normalize();
  return Eigen::Affine3f(Eigen::AngleAxisf(static_cast<float>(rotation), axis));
}

}  // namespace

// The roll-aligned poses of one neighbour view onto the cluster (view frame -> camera).
std::vector<Eigen::Isometry3f> RollAlignments(const ViewSignature& mine,
                                              const ViewSignature& theirs) {
  const Eigen::Vector3f c_scene = mine.centroid, c_view = theirs.centroid;
  std::vector<Eigen::Isometry3f> out;
  for (const float roll_deg : RollPeaks(mine.roll_histogram, theirs.roll_histogram)) {
    const Eigen::Affine3f roll(Eigen::AngleAxisf(
        -static_cast<float>(static_cast<double>(roll_deg) * M_PI / 180), Eigen::Vector3f::UnitZ()));
    const Eigen::Affine3f rotation =
        ToOpticalAxis(c_scene).inverse() * roll * ToOpticalAxis(c_view);
    Eigen::Matrix4f translation = Eigen::Matrix4f::Identity();
    const Eigen::Vector3f moved = rotation * c_view;
    translation(0, 3) = c_scene[0] - moved[0];
    translation(1, 3) = c_scene[1] - moved[1];
    translation(2, 3) = c_scene[2] - moved[2];
    // PCL returns the cluster -> view transform (the inverse of this); its inverse is taken
    // back here, as the code that called PCL did.
    const Eigen::Matrix4f view_to_cluster = translation * rotation.matrix();
    out.emplace_back(Eigen::Matrix4f(Eigen::Matrix4f(view_to_cluster.inverse()).inverse()));
  }
  if (out.empty()) out.push_back(Eigen::Isometry3f(Eigen::Translation3f(c_scene - c_view)));
  return out;
}

double Overlap(const std::vector<Eigen::Vector3f>& probe, const Eigen::Isometry3f& camera_from_view,
               const NearestPoints& cluster, float within_m) {
  const float within_sq = within_m * within_m;
  int near = 0;
  for (const Eigen::Vector3f& p : probe) near += cluster.AnyWithin(camera_from_view * p, within_sq);
  return static_cast<double>(near) / std::max<size_t>(probe.size(), 1);
}

std::vector<Candidate> RankCandidates(const FrameContext& frame, const DescribedCluster& d,
                                      const std::vector<SignatureMatches>& matches) {
  const std::vector<RecognitionModel>& models = frame.models();
  const MatchingOptions& matching = frame.options().matching;
  const CandidateOptions& options = frame.options().candidates;
  const NearestPoints& scene_index = *d.index;
  std::vector<Candidate> candidates;
  for (size_t si = 0; si < d.signatures.size(); ++si) {
    const ViewSignature& signature = d.signatures[si];
    const SignatureMatches& matched = matches[d.first_match + si];
    if (matched.nearest.empty()) continue;
    // The k nearest over all models, and the nearest views of a few other models: a similar
    // model (a bottle's lower half looks like a can) can fill all k places, and the coarse
    // overlap below, not the histogram distance, should decide between them.
    std::vector<Neighbour> chosen = matched.nearest;
    std::vector<char> has_model(models.size(), 0);
    for (const Neighbour& n : chosen) has_model[n.model] = 1;
    int others = 0;
    for (const Neighbour& n : matched.nearest_of_model) {
      if (others >= matching.max_other_models) break;
      if (has_model[n.model] ||
          n.distance > matching.other_model_distance_ratio * chosen[0].distance) {
        continue;
      }
      chosen.push_back(n);
      ++others;
    }
    for (const Neighbour& neighbour : chosen) {
      const ModelView& view = models[neighbour.model].views->views[neighbour.view];
      const std::vector<Eigen::Vector3f> probe =
          Subsample(view.points, static_cast<size_t>(options.overlap_points));
      const std::vector<Eigen::Vector3f> coarse_points =
          Subsample(probe, options.coarse_icp_points);
      for (const Eigen::Isometry3f& roll :
           RollAlignments(signature, view.signatures[frame.kind()][neighbour.signature])) {
        Candidate candidate{neighbour.model, neighbour.view, roll, 0};
        // A few coarse ICP steps first: the roll-aligned pose sits only where the centroids
        // say, and a large or partly hidden object's right view overlaps little from there.
        if (options.coarse_icp_iterations > 0) {
          IcpOptions coarse;
          coarse.iterations = options.coarse_icp_iterations;
          coarse.max_distance_m = options.coarse_icp_max_distance_m * d.distance_scale;
          const IcpResult r = AlignIcp(coarse_points, scene_index, roll, coarse);
          if (r.converged) candidate.camera_from_view = r.target_from_source;
        }
        candidate.overlap = Overlap(probe, candidate.camera_from_view, scene_index,
                                    options.overlap_distance_m * d.distance_scale);
        candidates.push_back(candidate);
      }
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.overlap > b.overlap; });
  // Each model's best first, then the rest by overlap: the coarse overlap is taken before ICP
  // and is too rough to let one model's views crowd out another's.
  std::vector<char> model_seen(models.size(), 0);
  std::vector<Candidate> firsts, rest;
  for (const Candidate& a : candidates) {
    if (!model_seen[a.model]) {
      model_seen[a.model] = 1;
      firsts.push_back(a);
    } else {
      rest.push_back(a);
    }
  }
  firsts.insert(firsts.end(), rest.begin(), rest.end());
  return firsts;
}

}  // namespace afford::recognition_internal
