#include "core/recognition/coarse_alignment.h"

#include <pcl/recognition/crh_alignment.h>

#include <algorithm>

#include "core/recognition/icp.h"
#include "core/recognition/pcl_cloud.h"

namespace afford::recognition_internal {
namespace {

// The roll-aligned poses of one neighbour view onto the cluster (view frame -> camera). PCL
// takes the clouds by non-const reference, hence the copies of the pointers.
std::vector<Eigen::Isometry3f> RollAlignments(Cloud::Ptr scene, const ViewSignature& mine,
                                              const ModelView& view, const ViewSignature& theirs) {
  pcl::PointCloud<pcl::Histogram<90>> crh_scene(1, 1), crh_view(1, 1);
  std::copy(mine.roll_histogram.begin(), mine.roll_histogram.end(), crh_scene[0].histogram);
  std::copy(theirs.roll_histogram.begin(), theirs.roll_histogram.end(), crh_view[0].histogram);
  pcl::CRHAlignment<pcl::PointXYZ, 90> alignment;
  // CRHAlignment keeps the clouds but aligns from the histograms and centroids alone.
  Cloud::Ptr view_cloud = ToCloud(view.points);
  alignment.setInputAndTargetView(scene, view_cloud);
  Eigen::Vector3f c_scene = mine.centroid, c_view = theirs.centroid;
  alignment.setInputAndTargetCentroids(c_scene, c_view);
  alignment.align(crh_scene, crh_view);
  std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> rolls;
  alignment.getTransforms(rolls);  // cluster -> view: inverted below
  std::vector<Eigen::Isometry3f> out;
  for (const Eigen::Matrix4f& r : rolls) out.emplace_back(Eigen::Matrix4f(r.inverse()));
  if (out.empty()) out.push_back(Eigen::Isometry3f(Eigen::Translation3f(c_scene - c_view)));
  return out;
}

}  // namespace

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
  const Cloud::Ptr scene = ToCloud(scene_index.points());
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
      for (const Eigen::Isometry3f& roll : RollAlignments(
               scene, signature, view, view.signatures[frame.kind()][neighbour.signature])) {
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
