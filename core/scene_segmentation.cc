#include "core/scene_segmentation.h"

#include "core/status_macros.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/flat_id_set.h"
#include "core/point_alignment.h"

namespace afford {
namespace {

// Sums of points and their outer products: a least-squares plane without keeping the points.
struct PlaneMoments {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  int count = 0;

  void Add(const Eigen::Vector3f& p) {
    const Eigen::Vector3d q = p.cast<double>();
    sum += q;
    outer.selfadjointView<Eigen::Upper>().rankUpdate(q);
    ++count;
  }

  // PCA plane through the points, normal towards the camera at the origin.
  TablePlane Fit() const {
    const Eigen::Vector3d mean = sum / count;
    const Eigen::Matrix3d cov =
        Eigen::Matrix3d(outer.selfadjointView<Eigen::Upper>()) - count * mean * mean.transpose();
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
    plane.inliers = count;
    return plane;
  }
};

// Plane through three points; false when they are (nearly) collinear.
bool PlaneThrough(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                  TablePlane* plane) {
  Eigen::Vector3f n = (b - a).cross(c - a);
  const float norm = n.norm();
  if (norm < 1e-9f) return false;
  plane->normal = n / norm;
  plane->offset_m = -plane->normal.dot(a);
  return true;
}

int CountWithin(const std::vector<Eigen::Vector3f>& points, const TablePlane& plane, float band) {
  int count = 0;
  for (const Eigen::Vector3f& p : points) count += std::abs(plane.SignedDistance(p)) <= band;
  return count;
}

}  // namespace

absl::StatusOr<TablePlane> FindTablePlane(const OrganizedCloud& cloud,
                                          const SegmentationOptions& options) {
  int valid = 0;
  std::vector<Eigen::Vector3f> sample;  // the pixel grid's valid points
  const int step = std::max(1, options.plane_sample_step_px);
  for (int y = 0; y < cloud.height_px; ++y) {
    for (int x = 0; x < cloud.width_px; ++x) {
      const Eigen::Vector3f& p = cloud.At(x, y);
      if (!std::isfinite(p.z())) continue;
      ++valid;
      if (x % step == 0 && y % step == 0) sample.push_back(p);
    }
  }
  if (sample.size() < 10) {
    return absl::FailedPreconditionError(
        absl::StrCat("only ", valid, " valid points: too few to find a supporting plane"));
  }
  // RANSAC. Each hypothesis is scored on a fixed subset of the sample (a plane holding a
  // share w of the points is told from one holding w - 5% by 2000 points), and sampling stops
  // once a better plane is unlikely: counting over every sample point for 300 hypotheses was
  // two thirds of the segmentation time (PCL's SACSegmentation, 13 ms of 20 per frame).
  std::mt19937 rng(options.seed);
  std::uniform_int_distribution<size_t> pick(0, sample.size() - 1);
  std::vector<Eigen::Vector3f> scoring;
  const size_t scoring_stride = std::max<size_t>(1, sample.size() / 2000);
  for (size_t i = 0; i < sample.size(); i += scoring_stride) scoring.push_back(sample[i]);
  const float band = static_cast<float>(options.plane_distance_m);
  TablePlane best;
  int best_count = -1;
  int needed = options.plane_iterations;
  for (int iteration = 0; iteration < needed; ++iteration) {
    TablePlane candidate;
    if (!PlaneThrough(sample[pick(rng)], sample[pick(rng)], sample[pick(rng)], &candidate)) {
      continue;
    }
    const int count = CountWithin(scoring, candidate, band);
    if (count <= best_count) continue;
    best_count = count;
    best = candidate;
    // Hypotheses for 99% confidence that three inliers were drawn at least once.
    const double share = static_cast<double>(count) / scoring.size();
    const double all_three = share * share * share;
    if (all_three > 1e-9) {
      const double enough = all_three >= 1 ? 1 : std::log(0.01) / std::log(1 - all_three);
      needed = std::min(options.plane_iterations, std::max(iteration + 1, static_cast<int>(enough) + 1));
    }
  }
  if (best_count <= 0) return absl::FailedPreconditionError("no supporting plane found in the frame");
  // Least-squares refits: on the sample's inliers, then twice on every inlier pixel.
  PlaneMoments on_sample;
  for (const Eigen::Vector3f& p : sample) {
    if (std::abs(best.SignedDistance(p)) <= band) on_sample.Add(p);
  }
  TablePlane plane = on_sample.count >= 3 ? on_sample.Fit() : best;
  for (int pass = 0; pass < 2; ++pass) {
    PlaneMoments inliers;
    for (const Eigen::Vector3f& p : cloud.points) {
      if (std::isfinite(p.z()) && std::abs(plane.SignedDistance(p)) <= band) inliers.Add(p);
    }
    if (inliers.count < 3) break;
    plane = inliers.Fit();
  }
  if (plane.inliers < 0.05 * valid) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the largest plane holds ", plane.inliers, " of ", valid,
        " valid points: no table-like supporting plane"));
  }
  return plane;
}

std::vector<std::vector<int>> ClusterPixels(const OrganizedCloud& cloud, const std::vector<int>& pixels,
                                            float tolerance_m, int min_pixels,
                                            const std::function<bool(const Eigen::Vector3f&)>& keep) {
  // Pixels gathered into voxels of half the tolerance: clustering (and `keep`) run on one
  // point per voxel, not per pixel (a 640 x 480 frame has tens of thousands of object pixels),
  // and every pixel takes its voxel's cluster.
  const float voxel = tolerance_m / 2;
  auto key_of = [voxel](const Eigen::Vector3f& p) {
    const auto cell = [voxel](float c) {
      return static_cast<uint64_t>(static_cast<int64_t>(std::floor(c / voxel)) + (1 << 20)) &
             0x1fffff;
    };
    return cell(p.x()) | (cell(p.y()) << 21) | (cell(p.z()) << 42);
  };
  FlatIdSet voxel_ids(pixels.size());  // std::unordered_map took 3 ms a frame here
  std::vector<uint64_t> voxel_keys;
  std::vector<int> voxel_of(pixels.size());  // per entry of `pixels`
  std::vector<Eigen::Vector3f> first;        // one point per voxel
  std::vector<int> voxel_pixels;             // pixels per voxel
  for (size_t n = 0; n < pixels.size(); ++n) {
    const Eigen::Vector3f& p = cloud.points[pixels[n]];
    const uint64_t key = key_of(p);
    const int id = voxel_ids.FindOrInsert(HashMix(kHashSeed, key), static_cast<int>(first.size()),
                                          [&](int other) { return voxel_keys[other] == key; });
    if (id == static_cast<int>(first.size())) {
      first.push_back(p);
      voxel_keys.push_back(key);
      voxel_pixels.push_back(0);
    }
    voxel_of[n] = id;
    ++voxel_pixels[id];
  }
  std::vector<Eigen::Vector3f> kept;
  std::vector<int> kept_voxel;
  for (size_t k = 0; k < first.size(); ++k) {
    if (keep && !keep(first[k])) continue;
    kept.push_back(first[k]);
    kept_voxel.push_back(static_cast<int>(k));
  }
  if (kept.empty()) return {};
  const std::vector<int> voxel_cluster = ClusterByDistance(kept, tolerance_m);
  const int cluster_count = *std::max_element(voxel_cluster.begin(), voxel_cluster.end()) + 1;
  // Clusters of pixels, the small ones dropped, largest first.
  std::vector<int> cluster_of_voxel(first.size(), -1);
  std::vector<int> pixel_count(cluster_count, 0);
  for (size_t j = 0; j < kept.size(); ++j) {
    cluster_of_voxel[kept_voxel[j]] = voxel_cluster[j];
    pixel_count[voxel_cluster[j]] += voxel_pixels[kept_voxel[j]];
  }
  std::vector<std::pair<int, int>> sizes;  // pixels, voxel cluster
  for (int c = 0; c < cluster_count; ++c) {
    if (pixel_count[c] >= min_pixels) sizes.emplace_back(pixel_count[c], c);
  }
  std::sort(sizes.begin(), sizes.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  std::vector<int> rank_of_cluster(cluster_count, -1);
  for (size_t r = 0; r < sizes.size(); ++r) rank_of_cluster[sizes[r].second] = static_cast<int>(r);
  std::vector<std::vector<int>> clusters(sizes.size());
  for (size_t n = 0; n < pixels.size(); ++n) {
    const int c = cluster_of_voxel[voxel_of[n]];
    if (c >= 0 && rank_of_cluster[c] >= 0) clusters[rank_of_cluster[c]].push_back(pixels[n]);
  }
  return clusters;
}

absl::StatusOr<SceneSegmentation> SegmentScene(const OrganizedCloud& cloud,
                                               const SegmentationOptions& options) {
  const size_t pixels = cloud.points.size();
  SceneSegmentation out;
  out.labels.assign(pixels, -1);
  ASSIGN_OR_RETURN(const TablePlane plane, FindTablePlane(cloud, options));
  out.plane = plane;
  const int step = std::max(1, options.plane_sample_step_px);

  // The table's outline: convex hull of its inliers in plane coordinates (on every 6th pixel
  // in x and y: the hull of every inlier pixel is the same up to a few pixels, well inside the
  // outline margin), and the points above the table.
  const Eigen::Vector3f u = plane.normal.unitOrthogonal();
  const Eigen::Vector3f v = plane.normal.cross(u);
  const int hull_step = 2 * step;
  std::vector<cv::Point2f> table_2d;
  std::vector<int> above_pixels;
  for (size_t i = 0; i < pixels; ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!std::isfinite(p.z())) continue;
    const float h = plane.SignedDistance(p);
    if (h >= options.min_height_m && h <= options.max_height_m) {
      above_pixels.push_back(static_cast<int>(i));
    }
    if (std::abs(h) > options.plane_distance_m) continue;
    out.labels[i] = 0;
    const int x = static_cast<int>(i % cloud.width_px), y = static_cast<int>(i / cloud.width_px);
    if (x % hull_step == 0 && y % hull_step == 0) table_2d.emplace_back(u.dot(p), v.dot(p));
  }
  std::vector<cv::Point2f> outline;
  cv::convexHull(table_2d, outline);

  // Voxels outside the table's outline (beyond the margin) are not on the table.
  out.clusters = ClusterPixels(
      cloud, above_pixels, static_cast<float>(options.cluster_tolerance_m), options.min_cluster_points,
      [&](const Eigen::Vector3f& p) {
        return cv::pointPolygonTest(outline, cv::Point2f(u.dot(p), v.dot(p)), true) >=
               -options.outline_margin_m;
      });
  for (size_t c = 0; c < out.clusters.size(); ++c) {
    for (const int i : out.clusters[c]) out.labels[i] = static_cast<int>(c) + 1;
  }
  return out;
}

}  // namespace afford
