#include "core/recognition/view_descriptors.h"

#include <pcl/common/centroid.h>
#include <pcl/features/esf.h>
#include <pcl/features/vfh.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/search/brute_force.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "absl/strings/str_cat.h"
#include "core/base/stopwatch.h"
#include "core/geometry/nearest_points.h"
#include "core/recognition/pcl_cloud.h"
#include "core/recognition/roll_histogram.h"

namespace afford {

using recognition_internal::CameraRollHistogram;
using recognition_internal::Cloud;
using recognition_internal::Normals;
using recognition_internal::ToCloud;

void ViewTimings::Add(const ViewTimings& t) {
  render_s += t.render_s;
  downsample_s += t.downsample_s;
  normals_s += t.normals_s;
  cvfh_s += t.cvfh_s;
  vfh_s += t.vfh_s;
  esf_s += t.esf_s;
  crh_s += t.crh_s;
}

absl::StatusOr<ViewDescriptor> ParseViewDescriptor(const std::string& name) {
  if (name == "cvfh" || name.empty()) return ViewDescriptor::kCvfh;
  if (name == "vfh") return ViewDescriptor::kVfh;
  if (name == "esf") return ViewDescriptor::kEsf;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown view descriptor '", name, "'; expected cvfh, vfh or esf"));
}

std::vector<Eigen::Vector3f> DownsampleToVoxels(const std::vector<Eigen::Vector3f>& points,
                                                double voxel_m) {
  Cloud out;
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(ToCloud(points));
  const float v = static_cast<float>(voxel_m);
  grid.setLeafSize(v, v, v);
  grid.filter(out);
  std::vector<Eigen::Vector3f> kept;
  kept.reserve(out.size());
  for (const auto& p : out) kept.emplace_back(p.x, p.y, p.z);
  return kept;
}

namespace {

// Normals towards the camera at the origin, by PCA over a radius; points with fewer than 3
// neighbours are dropped. `near` gets each kept point's neighbours within the radius (kept
// indices), for the smooth regions: one neighbour search serves both.
void NormalsOf(Cloud::Ptr& cloud, Normals::Ptr& normals, double radius_m, NeighbourLists& near) {
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud->size());
  for (const auto& p : *cloud) points.emplace_back(p.x, p.y, p.z);
  const NeighbourLists found = NeighboursWithin(points, static_cast<float>(radius_m * radius_m));
  Cloud::Ptr kept(new Cloud);
  normals.reset(new Normals);
  std::vector<int> kept_index(points.size(), -1);
  for (size_t i = 0; i < points.size(); ++i) {
    if (found.count(i) < 3) continue;
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (const int* j = found.begin(i); j != found.end(i); ++j) mean += points[*j];
    mean /= static_cast<float>(found.count(i));
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    for (const int* j = found.begin(i); j != found.end(i); ++j) {
      const Eigen::Vector3f d = points[*j] - mean;
      cov += d * d.transpose();
    }
    // The closed form in double: as exact as the iterative solver in float and cheaper; it
    // runs for every point of every cluster and view.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(cov.cast<double>());
    Eigen::Vector3f n = solver.eigenvectors().col(0).cast<float>();
    if (n.dot(-points[i]) < 0) n = -n;
    const Eigen::Vector3f lambda = solver.eigenvalues().cast<float>();
    const float sum = lambda.sum();
    pcl::Normal normal;
    normal.normal_x = n.x();
    normal.normal_y = n.y();
    normal.normal_z = n.z();
    normal.curvature = sum > 0 ? lambda[0] / sum : 0;
    kept_index[i] = static_cast<int>(kept->size());
    normals->push_back(normal);
    kept->push_back((*cloud)[i]);
  }
  // The kept points' lists in kept indices (still in index order: kept keeps the order).
  near.start.assign(1, 0);
  near.indices.clear();
  for (size_t i = 0; i < points.size(); ++i) {
    if (kept_index[i] < 0) continue;
    for (const int* j = found.begin(i); j != found.end(i); ++j) {
      if (kept_index[*j] >= 0) near.indices.push_back(kept_index[*j]);
    }
    near.start.push_back(static_cast<int>(near.indices.size()));
  }
  cloud = kept;
}

// CVFH's smooth regions (Aldoma et al. 2011, as PCL's CVFHEstimation finds them): points
// joined through neighbours within `tolerance_m` whose normals differ by less than
// `max_angle_rad`; regions of at least `min_points`. `near`: each point's neighbours within
// at least the tolerance.
std::vector<std::vector<int>> SmoothRegions(const Cloud& cloud, const Normals& normals,
                                            const NeighbourLists& near, double tolerance_m,
                                            double max_angle_rad, size_t min_points) {
  const float radius_sq = static_cast<float>(tolerance_m * tolerance_m);
  const float min_cos = static_cast<float>(std::cos(max_angle_rad));
  std::vector<char> done(cloud.size(), 0);
  std::vector<std::vector<int>> regions;
  for (size_t seed = 0; seed < done.size(); ++seed) {
    if (done[seed]) continue;
    done[seed] = 1;
    std::vector<int> region = {static_cast<int>(seed)};
    for (size_t at = 0; at < region.size(); ++at) {
      const int p = region[at];
      const Eigen::Vector3f np = normals[p].getNormalVector3fMap();
      const Eigen::Vector3f xp = cloud[p].getVector3fMap();
      for (const int* q_at = near.begin(p); q_at != near.end(p); ++q_at) {
        const int q = *q_at;
        if (done[q] || (cloud[q].getVector3fMap() - xp).squaredNorm() > radius_sq ||
            np.dot(normals[q].getNormalVector3fMap()) < min_cos) {
          continue;
        }
        done[q] = 1;
        region.push_back(q);
      }
    }
    if (region.size() >= min_points) regions.push_back(std::move(region));
  }
  return regions;
}

}  // namespace

ViewSignatures DescribeView(const std::vector<Eigen::Vector3f>& points, double voxel_m,
                            double normal_radius_m, const std::vector<ViewDescriptor>& kinds,
                            ViewTimings* timings) {
  Cloud::Ptr cloud = ToCloud(points);
  ViewTimings unused;
  ViewTimings& t = timings != nullptr ? *timings : unused;
  auto start = std::chrono::steady_clock::now();
  ViewSignatures out;
  auto wanted = [&](ViewDescriptor d) {
    return std::find(kinds.begin(), kinds.end(), d) != kinds.end();
  };
  Normals::Ptr normals;
  NeighbourLists near;
  NormalsOf(cloud, normals, normal_radius_m, near);
  t.normals_s += SecondsSince(start);
  if (cloud->size() < 20) return out;
  // VFH takes every point and never searches, but PCL's features index their cloud for
  // the search they are given, or build a k-d tree when given none: brute force is given,
  // which only keeps the cloud.
  const auto no_search = std::make_shared<pcl::search::BruteForce<pcl::PointXYZ>>();
  Eigen::Vector4f c4;
  pcl::compute3DCentroid(*cloud, c4);
  const Eigen::Vector3f centroid = c4.head<3>();
  Eigen::Vector3f mean_normal = Eigen::Vector3f::Zero();
  for (const auto& n : *normals) mean_normal += Eigen::Vector3f(n.normal_x, n.normal_y, n.normal_z);
  if (mean_normal.norm() > 0) mean_normal.normalize();
  // VFH and ESF describe the whole view: they share its centroid, normal and roll histogram.
  ViewSignature whole;
  whole.centroid = centroid;
  whole.normal = mean_normal;
  if (wanted(ViewDescriptor::kVfh) || wanted(ViewDescriptor::kEsf)) {
    start = std::chrono::steady_clock::now();
    whole.roll_histogram = CameraRollHistogram(*normals, centroid);
    t.crh_s += SecondsSince(start);
  }

  if (wanted(ViewDescriptor::kCvfh)) {  // one histogram per smooth region
    start = std::chrono::steady_clock::now();
    // As PCL's CVFHEstimation with a curvature threshold of 1 (every point) and the normals
    // found above, without its second normal estimation: a VFH per region, seen from the
    // region's centroid and mean normal, size component filled.
    // The region tolerance (3 voxels) is within the normal radius, so the normals'
    // neighbour lists hold every pair the regions need.
    std::vector<std::vector<int>> regions = SmoothRegions(
        *cloud, *normals, near, std::min(voxel_m * 3, normal_radius_m), 5.0 / 180 * M_PI, 30);
    std::vector<std::pair<Eigen::Vector3f, Eigen::Vector3f>> anchors;  // centroid, normal
    for (const std::vector<int>& region : regions) {
      Eigen::Vector3f c = Eigen::Vector3f::Zero(), n = Eigen::Vector3f::Zero();
      for (int i : region) {
        c += (*cloud)[i].getVector3fMap();
        n += (*normals)[i].getNormalVector3fMap();
      }
      anchors.emplace_back(c / static_cast<float>(region.size()), n.normalized());
    }
    if (anchors.empty()) anchors.emplace_back(centroid, mean_normal);  // no smooth region
    for (const auto& [region_centroid, region_normal] : anchors) {
      pcl::VFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> vfh;
      vfh.setInputCloud(cloud);
      vfh.setInputNormals(normals);
      vfh.setSearchMethod(no_search);
      vfh.setUseGivenNormal(true);
      vfh.setUseGivenCentroid(true);
      vfh.setNormalToUse(region_normal);
      vfh.setCentroidToUse(region_centroid);
      vfh.setNormalizeBins(false);
      vfh.setNormalizeDistance(true);
      vfh.setFillSizeComponent(true);
      pcl::PointCloud<pcl::VFHSignature308> histogram;
      vfh.compute(histogram);
      if (histogram.empty()) continue;
      ViewSignature s;
      s.histogram.assign(histogram[0].histogram, histogram[0].histogram + 308);
      s.centroid = region_centroid;
      s.normal = region_normal;
      s.roll_histogram = CameraRollHistogram(*normals, s.centroid);
      out[static_cast<int>(ViewDescriptor::kCvfh)].push_back(std::move(s));
    }
    t.cvfh_s += SecondsSince(start);
  }
  if (wanted(ViewDescriptor::kVfh)) {
    start = std::chrono::steady_clock::now();
    pcl::VFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> vfh;
    vfh.setInputCloud(cloud);
    vfh.setInputNormals(normals);
    vfh.setSearchMethod(no_search);
    pcl::PointCloud<pcl::VFHSignature308> histogram;
    vfh.compute(histogram);
    if (!histogram.empty()) {
      ViewSignature s = whole;
      s.histogram.assign(histogram[0].histogram, histogram[0].histogram + 308);
      out[static_cast<int>(ViewDescriptor::kVfh)].push_back(std::move(s));
    }
    t.vfh_s += SecondsSince(start);
  }
  if (wanted(ViewDescriptor::kEsf)) {  // shape functions, no normals
    start = std::chrono::steady_clock::now();
    pcl::ESFEstimation<pcl::PointXYZ, pcl::ESFSignature640> esf;
    esf.setInputCloud(cloud);
    pcl::PointCloud<pcl::ESFSignature640> histogram;
    esf.compute(histogram);
    if (!histogram.empty()) {
      ViewSignature s = whole;
      s.histogram.assign(histogram[0].histogram, histogram[0].histogram + 640);
      out[static_cast<int>(ViewDescriptor::kEsf)].push_back(std::move(s));
    }
    t.esf_s += SecondsSince(start);
  }
  return out;
}

std::vector<float> PoolHistogram(const std::vector<float>& histogram) {
  std::vector<float> pooled((histogram.size() + kPooledBins - 1) / kPooledBins, 0.0f);
  for (size_t i = 0; i < histogram.size(); ++i) pooled[i / kPooledBins] += histogram[i];
  return pooled;
}

}  // namespace afford
