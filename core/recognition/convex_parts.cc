#include "core/recognition/convex_parts.h"

#include <pcl/point_types.h>
#include <pcl/segmentation/lccp_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <algorithm>
#include <cstdint>
#include <map>

namespace afford::recognition_internal {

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
  lccp.setMinSegmentSize(3);
  lccp.segment();
  pcl::PointCloud<pcl::PointXYZL>::Ptr labelled = supervoxels.getLabeledCloud();
  lccp.relabelCloud(*labelled);

  // The labelled cloud holds the input points in their order; label 0: in no supervoxel.
  std::map<uint32_t, std::vector<int>> by_label;
  for (size_t i = 0; i < labelled->size() && i < pixels.size(); ++i) {
    if ((*labelled)[i].label != 0) by_label[(*labelled)[i].label].push_back(pixels[i]);
  }
  std::vector<std::vector<int>> parts;
  for (auto& [label, part] : by_label) {
    if (static_cast<int>(part.size()) < options.min_pixels) continue;
    std::sort(part.begin(), part.end());
    parts.push_back(std::move(part));
  }
  std::sort(parts.begin(), parts.end(), [](const std::vector<int>& a, const std::vector<int>& b) {
    return a.size() != b.size() ? a.size() > b.size() : a.front() < b.front();
  });
  return parts;
}

}  // namespace afford::recognition_internal
