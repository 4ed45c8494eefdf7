#pragma once
// Internal to core/recognition: from a cluster's matched views to candidate poses. Each
// neighbour view is roll-aligned onto the cluster (CRH), moved by a few coarse ICP steps, and
// ranked by how much of it then overlaps the cluster.

#include <Eigen/Geometry>
#include <vector>

#include "core/geometry/nearest_points.h"
#include "core/recognition/frame_context.h"
#include "core/recognition/matching.h"

namespace afford::recognition_internal {

struct Candidate {
  int model = -1, view = -1;
  Eigen::Isometry3f camera_from_view = Eigen::Isometry3f::Identity();
  double overlap = 0;
};

// The share of `probe` (view points) that lands within `within_m` of the cluster when moved by
// `camera_from_view`.
double Overlap(const std::vector<Eigen::Vector3f>& probe, const Eigen::Isometry3f& camera_from_view,
               const NearestPoints& cluster, float within_m);

// The poses (view frame -> camera) that roll-align a view onto a cluster by their camera roll
// histograms and centroids (CRH, as PCL's CRHAlignment): one per correlation peak, or the
// centroid shift alone when there is none.
std::vector<Eigen::Isometry3f> RollAlignments(const ViewSignature& cluster,
                                              const ViewSignature& view);

// The candidate poses of a cluster from its signatures' matches (`matches[first_match + s]`
// for its signature s): each model's best by coarse overlap first, then the rest by overlap.
std::vector<Candidate> RankCandidates(const FrameContext& frame, const DescribedCluster& cluster,
                                      const std::vector<SignatureMatches>& matches);

}  // namespace afford::recognition_internal
