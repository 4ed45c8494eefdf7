#include "core/scene_segmentation.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>
#include <pcl/ModelCoefficients.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "absl/strings/str_cat.h"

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

absl::StatusOr<SceneSegmentation> SegmentScene(const OrganizedCloud& cloud,
                                               const SegmentationOptions& options) {
  const size_t pixels = cloud.points.size();
  SceneSegmentation out;
  out.labels.assign(pixels, -1);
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
  out.plane = plane;

  // The table's outline: convex hull of its inliers in plane coordinates.
  const Eigen::Vector3f u = plane.normal.unitOrthogonal();
  const Eigen::Vector3f v = plane.normal.cross(u);
  std::vector<cv::Point2f> table_2d;
  for (size_t i = 0; i < pixels; ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!std::isfinite(p.z()) || std::abs(plane.SignedDistance(p)) > options.plane_distance_m) {
      continue;
    }
    out.labels[i] = 0;
    table_2d.emplace_back(u.dot(p), v.dot(p));
  }
  std::vector<cv::Point2f> outline;
  cv::convexHull(table_2d, outline);

  pcl::PointCloud<pcl::PointXYZ>::Ptr above(new pcl::PointCloud<pcl::PointXYZ>);
  std::vector<int> above_pixel;
  for (size_t i = 0; i < pixels; ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!std::isfinite(p.z())) continue;
    const float h = plane.SignedDistance(p);
    if (h < options.min_height_m || h > options.max_height_m) continue;
    const double inside = cv::pointPolygonTest(outline, cv::Point2f(u.dot(p), v.dot(p)), true);
    if (inside < -options.outline_margin_m) continue;
    above->push_back({p.x(), p.y(), p.z()});
    above_pixel.push_back(static_cast<int>(i));
  }
  if (above->empty()) return out;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(above);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> clustering;
  clustering.setClusterTolerance(options.cluster_tolerance_m);
  clustering.setMinClusterSize(options.min_cluster_points);
  clustering.setMaxClusterSize(static_cast<int>(above->size()));
  clustering.setSearchMethod(tree);
  clustering.setInputCloud(above);
  std::vector<pcl::PointIndices> clusters;
  clustering.extract(clusters);
  std::sort(clusters.begin(), clusters.end(), [](const auto& a, const auto& b) {
    return a.indices.size() > b.indices.size();
  });
  for (size_t k = 0; k < clusters.size(); ++k) {
    std::vector<int> members;
    members.reserve(clusters[k].indices.size());
    for (int j : clusters[k].indices) {
      members.push_back(above_pixel[j]);
      out.labels[above_pixel[j]] = static_cast<int>(k) + 1;
    }
    std::sort(members.begin(), members.end());
    out.clusters.push_back(std::move(members));
  }
  return out;
}

}  // namespace afford
