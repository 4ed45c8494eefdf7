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
// connection is convex or within `concavity_tolerance_deg` of flat.

#include <vector>

#include "core/frames/depth_frame.h"

namespace afford::recognition_internal {

struct ConvexPartsOptions {
  float voxel_m = 0.005f;  // the supervoxels' voxels (times the frame's distance scale)
  float seed_m = 0.015f;   // and their seeds' spacing, about a supervoxel's size
  float concavity_tolerance_deg = 10;
  int min_pixels = 250;  // a part with fewer pixels is left out
};

// The convex parts of the cluster `pixels` (indices into `cloud`) with at least
// `min_pixels` pixels each, largest first, each in ascending order; fewer than two when the
// cluster does not fall apart so.
std::vector<std::vector<int>> ConvexParts(const OrganizedCloud& cloud,
                                          const std::vector<int>& pixels,
                                          const ConvexPartsOptions& options);

}  // namespace afford::recognition_internal
