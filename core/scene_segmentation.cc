#include "core/scene_segmentation.h"

#include "core/status_macros.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>
#include <pcl/ModelCoefficients.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "absl/strings/str_cat.h"
#include "core/point_alignment.h"

namespace afford {
namespace {

// Least-squares plane through points (PCA), normal towards the camera at the origin.
TablePlane FitPlane(const std::vector<Eigen::Vector3f>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p.cast<double>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  Eigen::Vector3d n = solver.eigenvectors().col(0);
  double offset = -n.dot(mean);
  if (offset < 0) {
    n = -n;
    offset = -offset;
  }
  TablePlane plane;
  plane.normal = n.cast<float>();
  plane.offset_m = static_cast<float>(offset);
  return plane;
}

}  // namespace

absl::StatusOr<TablePlane> FindTablePlane(const OrganizedCloud& cloud,
                                          const SegmentationOptions& options) {
  int valid = 0;
  pcl::PointCloud<pcl::PointXYZ>::Ptr sample(new pcl::PointCloud<pcl::PointXYZ>);
  const int step = std::max(1, options.plane_sample_step_px);
  for (int y = 0; y < cloud.height_px; ++y) {
    for (int x = 0; x < cloud.width_px; ++x) {
      const Eigen::Vector3f& p = cloud.At(x, y);
      if (!std::isfinite(p.z())) continue;
      ++valid;
      if (x % step == 0 && y % step == 0) sample->push_back({p.x(), p.y(), p.z()});
    }
  }
  if (sample->size() < 10) {
    return absl::FailedPreconditionError(
        absl::StrCat("only ", valid, " valid points: too few to find a supporting plane"));
  }
  // RANSAC on the subsample, then a least-squares refit on every inlier of the full cloud.
  pcl::SACSegmentation<pcl::PointXYZ> ransac;
  ransac.setModelType(pcl::SACMODEL_PLANE);
  ransac.setMethodType(pcl::SAC_RANSAC);
  ransac.setDistanceThreshold(options.plane_distance_m);
  ransac.setMaxIterations(options.plane_iterations);
  ransac.setOptimizeCoefficients(false);
  ransac.setInputCloud(sample);
  srand(options.seed);  // PCL's RANSAC samples with rand()
  pcl::PointIndices sample_inliers;
  pcl::ModelCoefficients coefficients;
  ransac.segment(sample_inliers, coefficients);
  if (coefficients.values.size() != 4 || sample_inliers.indices.empty()) {
    return absl::FailedPreconditionError("no supporting plane found in the frame");
  }
  TablePlane plane;
  plane.normal = Eigen::Vector3f(coefficients.values[0], coefficients.values[1],
                                 coefficients.values[2]);
  plane.offset_m = coefficients.values[3] / plane.normal.norm();
  plane.normal.normalize();
  if (plane.offset_m < 0) {
    plane.normal = -plane.normal;
    plane.offset_m = -plane.offset_m;
  }
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<Eigen::Vector3f> inliers;
    for (const Eigen::Vector3f& p : cloud.points) {
      if (std::isfinite(p.z()) && std::abs(plane.SignedDistance(p)) <= options.plane_distance_m) {
        inliers.push_back(p);
      }
    }
    if (inliers.size() < 3) break;
    plane = FitPlane(inliers);
    plane.inliers = static_cast<int>(inliers.size());
  }
  if (plane.inliers < 0.05 * valid) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the largest plane holds ", plane.inliers, " of ", valid,
        " valid points: no table-like supporting plane"));
  }
  return plane;
}

absl::StatusOr<SceneSegmentation> SegmentScene(const OrganizedCloud& cloud,
                                               const SegmentationOptions& options) {
  const size_t pixels = cloud.points.size();
  SceneSegmentation out;
  out.labels.assign(pixels, -1);
  ASSIGN_OR_RETURN(const TablePlane plane, FindTablePlane(cloud, options));
  out.plane = plane;
  const int step = std::max(1, options.plane_sample_step_px);

  // The table's outline: convex hull of its inliers in plane coordinates (on the RANSAC
  // sample's grid: the hull of every inlier pixel is the same up to a pixel, at 9x the cost).
  const Eigen::Vector3f u = plane.normal.unitOrthogonal();
  const Eigen::Vector3f v = plane.normal.cross(u);
  std::vector<cv::Point2f> table_2d;
  for (size_t i = 0; i < pixels; ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!std::isfinite(p.z()) || std::abs(plane.SignedDistance(p)) > options.plane_distance_m) {
      continue;
    }
    out.labels[i] = 0;
    const int x = static_cast<int>(i % cloud.width_px), y = static_cast<int>(i / cloud.width_px);
    if (x % step == 0 && y % step == 0) table_2d.emplace_back(u.dot(p), v.dot(p));
  }
  std::vector<cv::Point2f> outline;
  cv::convexHull(table_2d, outline);

  // Points above the table, gathered into voxels of half the cluster tolerance:
  // clustering and the outline test run on one point per voxel, not per pixel (a 640 x 480
  // frame has tens of thousands of object pixels), and every pixel takes its voxel's cluster.
  const float voxel = static_cast<float>(options.cluster_tolerance_m / 2);
  std::unordered_map<uint64_t, int> voxel_of_key;
  std::vector<int> voxel_of_pixel(pixels, -1);
  std::vector<Eigen::Vector3f> above;  // one point per voxel
  std::vector<int> voxel_pixels;  // pixels per voxel
  auto key_of = [voxel](const Eigen::Vector3f& p) {
    const auto cell = [voxel](float c) {
      return static_cast<uint64_t>(static_cast<int64_t>(std::floor(c / voxel)) + (1 << 20)) &
             0x1fffff;
    };
    return cell(p.x()) | (cell(p.y()) << 21) | (cell(p.z()) << 42);
  };
  for (size_t i = 0; i < pixels; ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!std::isfinite(p.z())) continue;
    const float h = plane.SignedDistance(p);
    if (h < options.min_height_m || h > options.max_height_m) continue;
    auto [it, added] = voxel_of_key.emplace(key_of(p), static_cast<int>(above.size()));
    if (added) {
      above.push_back(p);
      voxel_pixels.push_back(0);
    }
    voxel_of_pixel[i] = it->second;
    ++voxel_pixels[it->second];
  }
  // Voxels outside the table's outline (beyond the margin) are not on the table.
  std::vector<Eigen::Vector3f> kept;
  std::vector<int> kept_voxel;
  for (size_t k = 0; k < above.size(); ++k) {
    const Eigen::Vector3f& p = above[k];
    const double inside = cv::pointPolygonTest(outline, cv::Point2f(u.dot(p), v.dot(p)), true);
    if (inside < -options.outline_margin_m) continue;
    kept.push_back(p);
    kept_voxel.push_back(static_cast<int>(k));
  }
  if (kept.empty()) return out;
  const std::vector<int> voxel_cluster =
      ClusterByDistance(kept, static_cast<float>(options.cluster_tolerance_m));
  const int cluster_count =
      voxel_cluster.empty() ? 0 : *std::max_element(voxel_cluster.begin(), voxel_cluster.end()) + 1;
  // Clusters of pixels, the small ones dropped, largest first.
  std::vector<int> cluster_of_voxel(above.size(), -1);
  std::vector<int> pixel_count(cluster_count, 0);
  for (size_t j = 0; j < kept.size(); ++j) {
    cluster_of_voxel[kept_voxel[j]] = voxel_cluster[j];
    pixel_count[voxel_cluster[j]] += voxel_pixels[kept_voxel[j]];
  }
  std::vector<std::pair<int, int>> sizes;  // pixels, voxel cluster
  for (int c = 0; c < cluster_count; ++c) {
    if (pixel_count[c] >= options.min_cluster_points) sizes.emplace_back(pixel_count[c], c);
  }
  std::sort(sizes.begin(), sizes.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  std::vector<int> rank_of_cluster(cluster_count, -1);
  for (size_t r = 0; r < sizes.size(); ++r) rank_of_cluster[sizes[r].second] = static_cast<int>(r);
  out.clusters.assign(sizes.size(), {});
  for (size_t i = 0; i < pixels; ++i) {
    if (voxel_of_pixel[i] < 0) continue;
    const int c = cluster_of_voxel[voxel_of_pixel[i]];
    if (c < 0 || rank_of_cluster[c] < 0) continue;
    out.labels[i] = rank_of_cluster[c] + 1;
    out.clusters[rank_of_cluster[c]].push_back(static_cast<int>(i));  // pixel order: sorted
  }
  return out;
}

}  // namespace afford
