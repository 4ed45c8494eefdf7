#include "core/recognition/convex_parts.h"

#include <pcl/point_types.h>
#include <pcl/segmentation/lccp_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <algorithm>
#include <cstdint>
#include <iterator>
#include <map>
#include <set>

namespace afford::recognition_internal {

std::vector<std::vector<uint32_t>> JoinSmallSegments(
    std::vector<std::vector<uint32_t>> segments, const std::multimap<uint32_t, uint32_t>& adjacency,
    size_t max_small) {
  // The empty ones dropped, the rest by their lowest label (each ascending already).
  auto in_order = [&segments] {
    segments.erase(std::remove_if(segments.begin(), segments.end(),
                                  [](const std::vector<uint32_t>& s) { return s.empty(); }),
                   segments.end());
    std::sort(segments.begin(), segments.end());
  };
  for (std::vector<uint32_t>& segment : segments) std::sort(segment.begin(), segment.end());
  in_order();
  std::map<uint32_t, size_t> segment_of;  // supervoxel label -> index into `segments`
  for (size_t i = 0; i < segments.size(); ++i) {
    for (const uint32_t label : segments[i]) segment_of[label] = i;
  }
  std::map<uint32_t, std::vector<uint32_t>> touching;  // both ways round
  for (const auto& [a, b] : adjacency) {
    touching[a].push_back(b);
    touching[b].push_back(a);
  }
  auto neighbours_of = [&](size_t i) {
    std::vector<size_t> out;
    for (const uint32_t label : segments[i]) {
      const auto around = touching.find(label);
      if (around == touching.end()) continue;
      for (const uint32_t other_label : around->second) {
        const auto other = segment_of.find(other_label);
        if (other != segment_of.end() && other->second != i) out.push_back(other->second);
      }
    }
    return out;
  };
  // An emptied segment has been joined to another; `stranded`: small with no neighbour.
  std::vector<bool> stranded(segments.size(), false);
  for (;;) {
    size_t small = segments.size();
    for (size_t i = 0; i < segments.size(); ++i) {
      if (segments[i].empty() || stranded[i] || segments[i].size() > max_small) continue;
      if (small == segments.size() || segments[i].size() < segments[small].size()) small = i;
    }
    if (small == segments.size()) break;
    size_t into = segments.size();
    for (const size_t n : neighbours_of(small)) {
      if (into == segments.size() || segments[n].size() > segments[into].size() ||
          (segments[n].size() == segments[into].size() && segments[n][0] < segments[into][0]))
        into = n;
    }
    if (into == segments.size()) {
      stranded[small] = true;
      continue;
    }
    for (const uint32_t label : segments[small]) segment_of[label] = into;
    std::vector<uint32_t> joined;
    std::merge(segments[into].begin(), segments[into].end(), segments[small].begin(),
               segments[small].end(), std::back_inserter(joined));
    segments[into] = std::move(joined);
    segments[small].clear();
  }
  in_order();
  return segments;
}

std::vector<std::vector<int>> ConvexParts(const OrganizedCloud& cloud,
                                          const std::vector<int>& pixels,
                                          const ConvexPartsOptions& options) {
  using Point = pcl::PointXYZRGBA;  // the supervoxels' point type; colour is not weighed
  pcl::PointCloud<Point>::Ptr points(new pcl::PointCloud<Point>);
  points->reserve(pixels.size());
  for (const int pixel : pixels) {
    Point p;
    p.getVector3fMap() = cloud.points[pixel];
    p.rgba = 0;
    points->push_back(p);
  }
  pcl::SupervoxelClustering<Point> supervoxels(options.voxel_m, options.seed_m);
  supervoxels.setUseSingleCameraTransform(false);
  supervoxels.setInputCloud(points);
  supervoxels.setColorImportance(0);
  supervoxels.setSpatialImportance(1);
  supervoxels.setNormalImportance(4);
  std::map<uint32_t, pcl::Supervoxel<Point>::Ptr> clusters;
  supervoxels.extract(clusters);
  if (clusters.size() < 2) return {};
  std::multimap<uint32_t, uint32_t> adjacency;
  supervoxels.getSupervoxelAdjacency(adjacency);

  pcl::LCCPSegmentation<Point> lccp;
  lccp.setConcavityToleranceThreshold(options.concavity_tolerance_deg);
  lccp.setSanityCheck(true);
  lccp.setSmoothnessCheck(true, options.voxel_m, options.seed_m, 0.1f);
  lccp.setKFactor(0);
  lccp.setInputSupervoxels(clusters, adjacency);
  lccp.setMinSegmentSize(0);  // small segments are joined below, in an order of our own
  lccp.segment();
  std::map<uint32_t, std::set<uint32_t>> supervoxels_of_segment;
  lccp.getSegmentToSupervoxelMap(supervoxels_of_segment);
  std::vector<std::vector<uint32_t>> segments;
  for (const auto& [segment, labels] : supervoxels_of_segment)
    segments.emplace_back(labels.begin(), labels.end());
  segments = JoinSmallSegments(std::move(segments), adjacency,
                               static_cast<size_t>(std::max(options.max_small_supervoxels, 0)));
  std::map<uint32_t, size_t> part_of;  // supervoxel label -> segment
  for (size_t i = 0; i < segments.size(); ++i) {
    for (const uint32_t label : segments[i]) part_of[label] = i;
  }

  // The labelled cloud holds the input points in their order; label 0: in no supervoxel.
  pcl::PointCloud<pcl::PointXYZL>::Ptr labelled = supervoxels.getLabeledCloud();
  std::vector<std::vector<int>> parts(segments.size());
  for (size_t i = 0; i < labelled->size() && i < pixels.size(); ++i) {
    const auto part = part_of.find((*labelled)[i].label);
    if (part != part_of.end()) parts[part->second].push_back(pixels[i]);
  }
  parts.erase(std::remove_if(parts.begin(), parts.end(),
                             [&](const std::vector<int>& part) {
                               return static_cast<int>(part.size()) < options.min_pixels;
                             }),
              parts.end());
  for (std::vector<int>& part : parts) {
    std::sort(part.begin(), part.end());
  }
  std::sort(parts.begin(), parts.end(), [](const std::vector<int>& a, const std::vector<int>& b) {
    return a.size() != b.size() ? a.size() > b.size() : a.front() < b.front();
  });
  return parts;
}

}  // namespace afford::recognition_internal
