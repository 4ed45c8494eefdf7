#pragma once
// Internal to core/recognition: a cluster of touching objects cut into its convex parts.
//
// Objects that touch make one Euclidean cluster, and a cluster of several objects resembles
// none of them: its signature matches no view of the right models, so no answer explains the
// first of them and the split of touching objects (frame_recognition.cc) never starts. Where
// two objects meet, their surfaces meet in a concave crease (a bottle standing before a box,
// a can lying against another), while each object's own surface is mostly convex or smooth.
// PCL's locally convex connected patches (LCCP, Stein et al. 2014) cut the cluster there: its
// points are grouped into supervoxels, and neighbouring supervoxels join where their
// connection is convex or within `concavity_tolerance_deg` of flat. Segments of a few
// supervoxels are then joined to their largest neighbour (JoinSmallSegments), in an order of
// their own: PCL's LCCP joins them in the order of its graph's vertices, which are pointers, so
// the same cluster could be cut differently from one run to the next.

#include <cstdint>
#include <map>
#include <vector>

#include "core/frames/depth_frame.h"

namespace afford::recognition_internal {

struct ConvexPartsOptions {
  float voxel_m = 0.005f;  // the supervoxels' voxels (times the frame's distance scale)
  float seed_m = 0.015f;   // and their seeds' spacing, about a supervoxel's size
  float concavity_tolerance_deg = 10;
  int max_small_supervoxels = 3;  // a segment of at most this many joins its largest neighbour
  int min_pixels = 250;           // a part with fewer pixels is left out
};

// The convex parts of the cluster `pixels` (indices into `cloud`) with at least
// `min_pixels` pixels each, largest first, each in ascending order; fewer than two when the
// cluster does not fall apart so.
std::vector<std::vector<int>> ConvexParts(const OrganizedCloud& cloud,
                                          const std::vector<int>& pixels,
                                          const ConvexPartsOptions& options);

// The segments (each a set of supervoxel labels) after every segment of at most `max_small`
// supervoxels that touches another (`adjacency`: supervoxel label pairs, either way round) is
// joined to its neighbour of the most supervoxels, smallest segments first; ties go to the
// segment of the lowest label. The answer depends on the segments and adjacency only, not on
// their order: each segment ascending, the segments by their lowest label.
std::vector<std::vector<uint32_t>> JoinSmallSegments(
    std::vector<std::vector<uint32_t>> segments, const std::multimap<uint32_t, uint32_t>& adjacency,
    size_t max_small);

}  // namespace afford::recognition_internal
