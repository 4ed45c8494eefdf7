#include "core/view_recognition.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <mutex>
#include <numeric>
#include <thread>

#include <omp.h>

#include <Eigen/Eigenvalues>
#include <pcl/common/centroid.h>
#include <pcl/features/crh.h>
#include <pcl/features/esf.h>
#include <pcl/features/vfh.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/recognition/crh_alignment.h>
#include <pcl/search/brute_force.h>

#include "absl/strings/str_cat.h"
#include "core/frame_verification.h"
#include "core/point_alignment.h"
#include "core/procedural_meshes.h"
#include "core/status_macros.h"
#include "core/rasterizer.h"

namespace afford {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Normals = pcl::PointCloud<pcl::Normal>;

Cloud::Ptr ToCloud(const std::vector<Eigen::Vector3f>& points) {
  Cloud::Ptr cloud(new Cloud);
  cloud->reserve(points.size());
  for (const auto& p : points) cloud->push_back({p.x(), p.y(), p.z()});
  return cloud;
}

Cloud::Ptr Downsample(const Cloud::Ptr& cloud, double voxel_m) {
  Cloud::Ptr out(new Cloud);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(cloud);
  const float v = static_cast<float>(voxel_m);
  grid.setLeafSize(v, v, v);
  grid.filter(*out);
  return out;
}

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
    // The closed form in double: as exact as the iterative solver in float, at half its
    // instructions (it runs for every point of every cluster and view).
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
                                            const NeighbourLists& near,
                                            double tolerance_m, double max_angle_rad,
                                            size_t min_points) {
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

std::array<float, 90> RollHistogram(const Cloud::Ptr& cloud, const Normals::Ptr& normals,
                                    const Eigen::Vector3f& centroid,
                                    const pcl::search::Search<pcl::PointXYZ>::Ptr& no_search) {
  pcl::CRHEstimation<pcl::PointXYZ, pcl::Normal, pcl::Histogram<90>> crh;
  crh.setSearchMethod(no_search);
  crh.setInputCloud(cloud);
  crh.setInputNormals(normals);
  Eigen::Vector4f c(centroid.x(), centroid.y(), centroid.z(), 1);
  crh.setCentroid(c);
  pcl::PointCloud<pcl::Histogram<90>> out;
  crh.compute(out);
  std::array<float, 90> h{};
  if (!out.empty()) std::copy(out[0].histogram, out[0].histogram + 90, h.begin());
  return h;
}

constexpr std::array<ViewDescriptor, 3> kAllViewDescriptors = {
    ViewDescriptor::kCvfh, ViewDescriptor::kVfh, ViewDescriptor::kEsf};

// The signatures of `kinds` of one partial view (points in its camera frame); the other
// kinds stay empty.
double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::array<std::vector<ViewSignature>, 3> Describe(Cloud::Ptr cloud, const ViewOptions& options,
                                                   const std::vector<ViewDescriptor>& kinds,
                                                   ViewTimings* timings = nullptr) {
  ViewTimings unused;
  ViewTimings& t = timings != nullptr ? *timings : unused;
  auto start = std::chrono::steady_clock::now();
  std::array<std::vector<ViewSignature>, 3> out;
  auto wanted = [&](ViewDescriptor d) {
    return std::find(kinds.begin(), kinds.end(), d) != kinds.end();
  };
  Normals::Ptr normals;
  NeighbourLists near;
  NormalsOf(cloud, normals, options.normal_radius_m, near);
  t.normals_s += SecondsSince(start);
  if (cloud->size() < 20) return out;
  // VFH and CRH take every point and never search, but PCL's features index their cloud for
  // the search they are given, or build a k-d tree when given none (9% of recognition's
  // instructions): brute force is given, which only keeps the cloud.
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
    whole.roll_histogram = RollHistogram(cloud, normals, centroid, no_search);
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
        *cloud, *normals, near, std::min(options.voxel_m * 3, options.normal_radius_m),
        5.0 / 180 * M_PI, 30);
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
      s.roll_histogram = RollHistogram(cloud, normals, s.centroid, no_search);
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

// A camera on `direction` (model frame, unit) looking at `target`.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& target, const Eigen::Vector3d& direction,
                         double distance) {
  const Eigen::Vector3d eye = target + distance * direction;
  const Eigen::Vector3d forward = -direction;
  Eigen::Vector3d helper = std::abs(forward.z()) < 0.9 ? Eigen::Vector3d::UnitZ()
                                                       : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d right = forward.cross(helper).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d model_from_camera;
  model_from_camera.col(0) = right;
  model_from_camera.col(1) = down;
  model_from_camera.col(2) = forward;
  Eigen::Isometry3d camera_from_model = Eigen::Isometry3d::Identity();
  camera_from_model.linear() = model_from_camera.transpose();
  camera_from_model.translation() = -(model_from_camera.transpose() * eye);
  return camera_from_model;
}

// A hypothesis's score and its halves from its verification.
void TakeVerification(const Verification& v, ObjectHypothesis& h) {
  h.score = v.score;
  h.rmse_m = v.rmse_m;
  h.model_support = v.precision;
  h.cluster_explained = v.recall;
}

// Runs work(i, thread) for i in [0, count) on up to `threads` threads (this one included).
void RunInParallel(size_t count, int threads, const std::function<void(size_t, int)>& work) {
  const int used = std::max(1, std::min<int>(threads, static_cast<int>(count)));
  std::atomic<size_t> next{0};
  auto run = [&](int thread) {
    // PCL's FFT in the roll histogram opens an OpenMP team for each 90-bin histogram; these
    // threads already fill the cores, and the team's idle members spin (10% of a frame).
    omp_set_num_threads(1);
    for (size_t i = next++; i < count; i = next++) work(i, thread);
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < used; ++t) workers.emplace_back(run, t);
  run(0);
  for (std::thread& w : workers) w.join();
}

// The clusters' indices, most pixels first (ties in index order).
std::vector<size_t> LargestFirst(const std::vector<std::vector<int>>& clusters) {
  std::vector<size_t> order(clusters.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return clusters[a].size() > clusters[b].size(); });
  return order;
}

// The L1 distance of two histograms of `n` bins, in eight partial sums so that the compiler can
// vectorise the loop (one running sum is a dependency chain it may not reorder): matching
// scans the catalogue. Given up, with a result above `bound`, once the sum so far and
// `rest[b]` (a lower bound of the distance over the bins from block b on, b = i / kPooledBins)
// pass `bound`; otherwise exact, and the same float operations in the same order whatever
// the bound.
double BoundedL1(const float* a, const float* b, size_t n, const float* rest, double bound) {
  constexpr size_t kCheckEvery = 8 * kPooledBins;  // bins between checks of the bound
  static_assert(kPooledBins == 8, "the partial sums are one pooled block wide");
  float partial[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) partial[j] += std::abs(a[i + j] - b[i + j]);
    if ((i + 8) % kCheckEvery == 0 && i + 8 < n) {
      float so_far = 0;
      for (float p : partial) so_far += p;
      if (so_far + rest[(i + 8) / kPooledBins] > bound) return std::numeric_limits<double>::infinity();
    }
  }
  double d = 0;
  for (; i < n; ++i) d += std::abs(a[i] - b[i]);
  for (float p : partial) d += p;
  return d;
}

// The pooled lower bound of two histograms' L1 distance, in four partial sums (vectorised).
float PooledDistance(const float* a, const float* b, size_t blocks) {
  float partial[4] = {0, 0, 0, 0};
  size_t i = 0;
  for (; i + 4 <= blocks; i += 4) {
    for (int j = 0; j < 4; ++j) partial[j] += std::abs(a[i + j] - b[i + j]);
  }
  for (; i < blocks; ++i) partial[0] += std::abs(a[i] - b[i]);
  return partial[0] + partial[1] + partial[2] + partial[3];
}

}  // namespace

std::vector<float> PoolHistogram(const std::vector<float>& histogram) {
  std::vector<float> pooled((histogram.size() + kPooledBins - 1) / kPooledBins, 0.0f);
  for (size_t i = 0; i < histogram.size(); ++i) pooled[i / kPooledBins] += histogram[i];
  return pooled;
}

namespace {

// The index of one kind, or nothing when its histograms are not all of one size (rows must be).
PooledSignatures PoolSignatures(const ModelViews& views, int kind) {
  PooledSignatures out;
  size_t bins = 0;
  for (const ModelView& view : views.views) {
    for (const ViewSignature& s : view.signatures[kind]) {
      if (bins == 0) bins = s.histogram.size();
      if (s.histogram.size() != bins) return {};
    }
  }
  out.bins = bins;
  out.blocks = (bins + kPooledBins - 1) / kPooledBins;
  for (uint32_t v = 0; v < views.views.size(); ++v) {
    const std::vector<ViewSignature>& signatures = views.views[v].signatures[kind];
    for (uint32_t s = 0; s < signatures.size(); ++s) {
      const std::vector<float> pooled = PoolHistogram(signatures[s].histogram);
      out.rows.insert(out.rows.end(), pooled.begin(), pooled.end());
      out.owners.emplace_back(v, s);
    }
  }
  return out;
}

// Whether `index` is the pooled form of the views' signatures of `kind`.
bool Indexes(const PooledSignatures& index, const ModelViews& views, int kind) {
  size_t count = 0;
  for (const ModelView& view : views.views) count += view.signatures[kind].size();
  return index.owners.size() == count && index.rows.size() == count * index.blocks;
}

}  // namespace

void IndexModelViews(ModelViews& views) {
  for (int kind = 0; kind < 3; ++kind) views.pooled[kind] = PoolSignatures(views, kind);
  views.round = FindRoundAxes(views.views);
}

bool RoundAxes::About(const Eigen::Vector3d& direction) const {
  if (Everywhere()) return true;
  const Eigen::Vector3d d = direction.normalized();
  for (const Eigen::Vector3d& axis : axes) {
    if (std::abs(axis.dot(d)) > std::cos(3.0 * M_PI / 180)) return true;
  }
  return false;
}

RoundAxes FindRoundAxes(const std::vector<ModelView>& views, double tolerance_m) {
  RoundAxes round;
  // The views' points in the model frame: every side, seen from 162 directions, densely.
  std::vector<Eigen::Vector3f> surface;
  for (const ModelView& view : views) {
    const Eigen::Isometry3f model_from_camera = view.camera_from_model.inverse().cast<float>();
    for (const Eigen::Vector3f& p : Subsample(view.points, 100)) surface.push_back(model_from_camera * p);
  }
  if (surface.size() < 100) return round;
  for (const Eigen::Vector3f& p : surface) round.centre += p.cast<double>();
  round.centre /= static_cast<double>(surface.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3f& p : surface) {
    const Eigen::Vector3d q = p.cast<double>() - round.centre;
    scatter += q * q.transpose();
  }
  const Eigen::Matrix3d axes = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors();
  const NearestPoints index(surface);
  const std::vector<Eigen::Vector3f> sample = Subsample(surface, 600);
  // The points are only so dense (a large model's views are subsampled more): a turned point
  // may land up to the gap between points from the nearest, so the gaps widen the tolerance.
  std::vector<float> gaps;
  for (const Eigen::Vector3f& p : sample) {
    int indices[NearestPoints::kFew];
    float sqs[NearestPoints::kFew], beyond_sq = 0;
    if (index.NearestFew(p, 0.05f * 0.05f, indices, sqs, &beyond_sq) >= 2) gaps.push_back(std::sqrt(sqs[1]));
  }
  if (gaps.empty()) return round;
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  const float limit = static_cast<float>(tolerance_m) + 1.5f * gaps[gaps.size() / 2];
  const float limit_sq = limit * limit;
  const Eigen::Vector3f centre = round.centre.cast<float>();
  for (int a = 0; a < 3; ++a) {
    bool round_about = true;
    for (const double degrees : {25.0, 90.0, 155.0}) {
      const Eigen::Matrix3f turn =
          Eigen::AngleAxisf(static_cast<float>(degrees * M_PI / 180), axes.col(a).cast<float>()).toRotationMatrix();
      size_t off = 0;
      for (const Eigen::Vector3f& p : sample) off += !index.AnyWithin(centre + turn * (p - centre), limit_sq);
      if (off > sample.size() / 100) {
        round_about = false;
        break;
      }
    }
    if (round_about) round.axes.push_back(axes.col(a));
  }
  return round;
}

// The catalogue is read model by model, so a model's nearest view is known when its last view
// has been compared; the listed models so far then set the bound for the next ones. The skips
// must never drop a signature that counts: the pooled sums are float sums in another order
// than the distance's, so the bound is widened by more than their rounding.
std::vector<SignatureMatches> MatchSignatures(const std::vector<const ViewSignature*>& mine,
                                              const std::vector<RecognitionModel>& models, int kind,
                                              size_t k, size_t models_listed, double model_distance_ratio) {
  auto nearer = [](const Neighbour& a, const Neighbour& b) { return a.distance < b.distance; };
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  if (models_listed == 0) model_distance_ratio = 0;  // no model listed: only the k nearest count
  struct Query {
    std::vector<float> pooled;
    std::vector<Neighbour> heap;  // max-heap of the k nearest so far
    std::vector<Neighbour> listed;  // the nearest models so far, nearest first
    Neighbour of_model{-1, -1, -1, kInfinity};  // the current model's nearest so far
    double nearest = kInfinity;
  };
  std::vector<Query> queries(mine.size());
  size_t most_blocks = 0;
  for (size_t s = 0; s < mine.size(); ++s) {
    queries[s].pooled = PoolHistogram(mine[s]->histogram);
    most_blocks = std::max(most_blocks, queries[s].pooled.size());
  }
  auto list_model = [&](Query& q) {
    if (q.of_model.model < 0 || models_listed == 0) return;
    if (q.listed.size() < models_listed || q.of_model.distance < q.listed.back().distance) {
      if (q.listed.size() == models_listed) q.listed.pop_back();
      q.listed.insert(std::upper_bound(q.listed.begin(), q.listed.end(), q.of_model, nearer), q.of_model);
    }
    q.of_model = {-1, -1, -1, kInfinity};
  };
  std::vector<float> rest(most_blocks + 1);
  PooledSignatures made_here;
  for (size_t m = 0; m < models.size(); ++m) {
    const ModelViews& model = *models[m].views;
    const PooledSignatures* index = &model.pooled[kind];
    if (!Indexes(*index, model, kind)) {  // a model built without IndexModelViews
      made_here = PoolSignatures(model, kind);
      index = &made_here;
    }
    for (size_t row = 0; row < index->owners.size(); ++row) {
      const float* pooled = index->rows.data() + row * index->blocks;
      const std::vector<float>* theirs = nullptr;  // read only when the pooled rows do not decide
      for (size_t s = 0; s < mine.size(); ++s) {
        Query& q = queries[s];
        const std::vector<float>& a = mine[s]->histogram;
        // What could still count: entering the k nearest, or being this model's nearest and
        // among the listed models, within the ratio of the nearest of all.
        const double for_heap = q.heap.size() < k ? kInfinity : q.heap.front().distance;
        double for_model = std::min(q.of_model.distance, model_distance_ratio * q.nearest);
        if (!q.listed.empty() && q.listed.size() >= models_listed) {
          for_model = std::min(for_model, q.listed.back().distance);
        }
        const double bound = std::max(for_heap, for_model) * (1 + 1e-5) + 1e-5;
        // Pooled rows are comparable when the histograms have the same size.
        const size_t blocks = a.size() == index->bins ? index->blocks : 0;
        if (blocks > 0 && PooledDistance(q.pooled.data(), pooled, blocks) > bound) continue;
        if (theirs == nullptr) {
          theirs = &model.views[index->owners[row].first].signatures[kind][index->owners[row].second].histogram;
        }
        const size_t n = std::min(a.size(), theirs->size());
        if (blocks == 0) std::fill(rest.begin(), rest.end(), 0.0f);  // no bound from the rows
        rest[blocks] = 0.0f;
        for (size_t b = blocks; b-- > 0;) rest[b] = rest[b + 1] + std::abs(q.pooled[b] - pooled[b]);
        const double distance = BoundedL1(a.data(), theirs->data(), n, rest.data(), bound);
        if (distance > bound) continue;
        const Neighbour found{static_cast<int>(m), static_cast<int>(index->owners[row].first),
                              static_cast<int>(index->owners[row].second), distance};
        if (found.distance < q.of_model.distance) q.of_model = found;
        q.nearest = std::min(q.nearest, found.distance);
        if (q.heap.size() < k) {
          q.heap.push_back(found);
          std::push_heap(q.heap.begin(), q.heap.end(), nearer);
        } else if (found.distance < q.heap.front().distance) {
          std::pop_heap(q.heap.begin(), q.heap.end(), nearer);
          q.heap.back() = found;
          std::push_heap(q.heap.begin(), q.heap.end(), nearer);
        }
      }
    }
    for (Query& q : queries) list_model(q);
  }
  std::vector<SignatureMatches> out(mine.size());
  for (size_t s = 0; s < mine.size(); ++s) {
    Query& q = queries[s];
    out[s].nearest = std::move(q.heap);
    std::sort_heap(out[s].nearest.begin(), out[s].nearest.end(), nearer);
    const double nearest = out[s].nearest.empty() ? kInfinity : out[s].nearest[0].distance;
    for (const Neighbour& n : q.listed) {
      if (n.distance <= model_distance_ratio * nearest) out[s].nearest_of_model.push_back(n);
    }
  }
  return out;
}

absl::StatusOr<ViewDescriptor> ParseViewDescriptor(const std::string& name) {
  if (name == "cvfh" || name.empty()) return ViewDescriptor::kCvfh;
  if (name == "vfh") return ViewDescriptor::kVfh;
  if (name == "esf") return ViewDescriptor::kEsf;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown view descriptor '", name, "'; expected cvfh, vfh or esf"));
}

std::string ViewOptionsKey(const ViewOptions& o) {
  return absl::StrCat("views-v2 subdiv=", o.sphere_subdivisions, " dist=", o.min_distance_m,
                      " voxel=", o.voxel_m, " normal=", o.normal_radius_m, " width=",
                      o.render_width_px, " points=", o.max_view_points);
}

namespace {

constexpr char kViewsMagic[4] = {'A', 'F', 'V', 'W'};
constexpr uint32_t kViewsFormat = 1;

template <typename T>
void Put(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <typename T>
void PutArray(std::string& out, const T* values, size_t count) {
  out.append(reinterpret_cast<const char*>(values), sizeof(T) * count);
}

// Reads from a byte range, failing (not crashing) on truncation.
class Reader {
 public:
  explicit Reader(std::string_view bytes) : bytes_(bytes) {}
  template <typename T>
  bool Get(T& value) { return GetArray(&value, 1); }
  template <typename T>
  bool GetArray(T* values, size_t count) {
    const size_t size = sizeof(T) * count;
    if (count > bytes_.size() || size > bytes_.size() - at_) return false;
    std::memcpy(values, bytes_.data() + at_, size);
    at_ += size;
    return true;
  }
  bool AtEnd() const { return at_ == bytes_.size(); }

 private:
  std::string_view bytes_;
  size_t at_ = 0;
};

}  // namespace

std::string SerializeModelViews(const ModelViews& views) {
  std::string out;
  out.append(kViewsMagic, 4);
  Put(out, kViewsFormat);
  Put(out, static_cast<uint32_t>(views.views.size()));
  for (const ModelView& v : views.views) {
    PutArray(out, v.camera_from_model.matrix().data(), 16);
    Put(out, static_cast<uint32_t>(v.points.size()));
    for (const Eigen::Vector3f& p : v.points) PutArray(out, p.data(), 3);
    for (const auto& kind : v.signatures) {
      Put(out, static_cast<uint32_t>(kind.size()));
      for (const ViewSignature& s : kind) {
        Put(out, static_cast<uint32_t>(s.histogram.size()));
        PutArray(out, s.histogram.data(), s.histogram.size());
        PutArray(out, s.centroid.data(), 3);
        PutArray(out, s.normal.data(), 3);
        PutArray(out, s.roll_histogram.data(), s.roll_histogram.size());
      }
    }
  }
  return out;
}

absl::StatusOr<ModelViews> DeserializeModelViews(std::string_view bytes) {
  auto corrupt = [](const char* what) {
    return absl::DataLossError(absl::StrCat("stored model views are corrupt: ", what));
  };
  Reader in(bytes);
  char magic[4];
  uint32_t format = 0, count = 0;
  if (!in.GetArray(magic, 4) || std::memcmp(magic, kViewsMagic, 4) != 0) return corrupt("no header");
  if (!in.Get(format) || format != kViewsFormat) return corrupt("unknown format version");
  if (!in.Get(count)) return corrupt("truncated");
  ModelViews out;
  for (uint32_t i = 0; i < count; ++i) {
    ModelView v;
    uint32_t points = 0;
    if (!in.GetArray(v.camera_from_model.matrix().data(), 16) || !in.Get(points)) {
      return corrupt("truncated view");
    }
    v.points.resize(points);
    for (Eigen::Vector3f& p : v.points) {
      if (!in.GetArray(p.data(), 3)) return corrupt("truncated points");
    }
    for (auto& kind : v.signatures) {
      uint32_t signatures = 0;
      if (!in.Get(signatures)) return corrupt("truncated signatures");
      for (uint32_t k = 0; k < signatures; ++k) {
        ViewSignature s;
        uint32_t bins = 0;
        if (!in.Get(bins) || bins > 4096) return corrupt("bad histogram");
        s.histogram.resize(bins);
        if (!in.GetArray(s.histogram.data(), bins) || !in.GetArray(s.centroid.data(), 3) ||
            !in.GetArray(s.normal.data(), 3) ||
            !in.GetArray(s.roll_histogram.data(), s.roll_histogram.size())) {
          return corrupt("truncated signature");
        }
        kind.push_back(std::move(s));
      }
    }
    out.views.push_back(std::move(v));
  }
  if (!in.AtEnd()) return corrupt("trailing bytes");
  IndexModelViews(out);
  return out;
}

absl::StatusOr<ModelViews> RenderModelViews(const TriangleMesh& mesh, const ViewOptions& options,
                                            ViewTimings* timings,
                                            const std::function<bool()>& cancelled) {
  if (mesh.faces.empty()) return absl::InvalidArgumentError("mesh has no faces to render");
  if (options.render_width_px < 64 || options.threads < 1) {
    return absl::InvalidArgumentError("views need a render width of at least 64 px and a thread");
  }
  const BoundingBox box = ComputeBoundingBox(mesh.vertices);
  const Eigen::Vector3d centre = (box.min + box.max) / 2;
  const double radius = box.Diagonal() / 2;
  const double distance = std::max(options.min_distance_m, 2.5 * radius);
  const TriangleMesh sphere = MakeIcosphere(1.0, options.sphere_subdivisions);
  PinholeCamera camera;  // a Kinect's field of view at the render size
  const double scale = options.render_width_px / 640.0;
  camera.width_px = options.render_width_px;
  camera.height_px = static_cast<int>(std::lround(480 * scale));
  camera.fx_px = camera.fy_px = 525 * scale;
  camera.cx_px = (camera.width_px - 1) / 2.0;
  camera.cy_px = (camera.height_px - 1) / 2.0;

  std::vector<std::optional<ModelView>> rendered(sphere.vertices.size());
  std::vector<ViewTimings> per_thread(options.threads);
  std::vector<RenderBuffers> buffers_of_thread(options.threads);
  std::atomic<bool> stop{false};
  RunInParallel(sphere.vertices.size(), options.threads, [&](size_t i, int thread) {
    if (stop || (cancelled && cancelled())) {
      stop = true;
      return;
    }
    ViewTimings& t = per_thread[thread];
    RenderBuffers& buffers = buffers_of_thread[thread];
    auto start = std::chrono::steady_clock::now();
    ModelView view;
    view.camera_from_model = LookAt(centre, sphere.vertices[i].normalized(), distance);
    buffers.Reset(camera.width_px, camera.height_px);
    RasterizeMesh(mesh, view.camera_from_model, camera, 0, buffers);
    std::vector<Eigen::Vector3f> points;
    for (int y = 0; y < camera.height_px; ++y) {
      for (int x = 0; x < camera.width_px; ++x) {
        const float z = buffers.depth_m[buffers.Index(x, y)];
        if (z <= 0) continue;
        points.emplace_back(static_cast<float>((x - camera.cx_px) / camera.fx_px * z),
                            static_cast<float>((y - camera.cy_px) / camera.fy_px * z), z);
      }
    }
    t.render_s += SecondsSince(start);
    if (points.size() < 50) return;
    start = std::chrono::steady_clock::now();
    Cloud::Ptr cloud = Downsample(ToCloud(points), options.voxel_m);
    const size_t stride =
        (cloud->size() + options.max_view_points - 1) / std::max(options.max_view_points, 1);
    for (size_t p = 0; p < cloud->size(); p += std::max<size_t>(stride, 1)) {
      view.points.emplace_back((*cloud)[p].x, (*cloud)[p].y, (*cloud)[p].z);
    }
    t.downsample_s += SecondsSince(start);
    view.signatures = Describe(cloud, options, {kAllViewDescriptors.begin(),
                                                kAllViewDescriptors.end()}, &t);
    rendered[i] = std::move(view);
  });
  if (stop) return absl::CancelledError("view rendering cancelled");

  ModelViews out;
  for (auto& view : rendered) {
    if (view) out.views.push_back(std::move(*view));
  }
  IndexModelViews(out);
  if (timings != nullptr) {
    for (const ViewTimings& t : per_thread) {
      timings->render_s += t.render_s;
      timings->downsample_s += t.downsample_s;
      timings->normals_s += t.normals_s;
      timings->cvfh_s += t.cvfh_s;
      timings->vfh_s += t.vfh_s;
      timings->esf_s += t.esf_s;
      timings->crh_s += t.crh_s;
    }
  }
  if (out.views.empty()) return absl::InvalidArgumentError("no view of the mesh had enough points");
  return out;
}

namespace {

struct Candidate {
  int model = -1, view = -1;
  Eigen::Isometry3f scene_from_view = Eigen::Isometry3f::Identity();
  double overlap = 0;
};

std::vector<Eigen::Vector3f> Transformed(const std::vector<Eigen::Vector3f>& points,
                                         const Eigen::Isometry3f& t) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(points.size());
  for (const Eigen::Vector3f& p : points) out.push_back(t * p);
  return out;
}

Eigen::Vector3d Centroid(const std::vector<Eigen::Vector3f>& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points) sum += p.cast<double>();
  return points.empty() ? sum : Eigen::Vector3d(sum / static_cast<double>(points.size()));
}

// The roll-aligned poses of one neighbour view onto the cluster (view frame -> scene).
// The coarse overlap that ranks candidate poses: the share of `probe` (view points) that
// lands within 1.5 cm of the cluster when moved by `scene_from_view`.
double Overlap(const std::vector<Eigen::Vector3f>& probe, const Eigen::Isometry3f& scene_from_view,
               const NearestPoints& cluster) {
  const float within_sq = 0.015f * 0.015f;
  int near = 0;
  for (const Eigen::Vector3f& p : probe) near += cluster.AnyWithin(scene_from_view * p, within_sq);
  return static_cast<double>(near) / std::max<size_t>(probe.size(), 1);
}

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

// Where each view's camera looks from (unit directions in the model frame) and the point all
// of them look at: to find the view nearest to how the camera sees a placed model.
struct ViewDirections {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> directions;
};

ViewDirections DirectionsOf(const ModelViews& views) {
  ViewDirections out;
  std::vector<Eigen::Vector3d> eyes;
  for (const ModelView& v : views.views) eyes.push_back(v.camera_from_model.inverse().translation());
  // The viewpoints sit evenly on a sphere around the target: their mean is its centre.
  for (const Eigen::Vector3d& eye : eyes) out.target += eye;
  out.target /= static_cast<double>(std::max<size_t>(eyes.size(), 1));
  for (const Eigen::Vector3d& eye : eyes) out.directions.push_back((eye - out.target).normalized());
  return out;
}

// The view taken from nearest the direction the camera sees the model from at
// `camera_from_object`.
size_t NearestView(const ViewDirections& directions, const Eigen::Isometry3d& camera_from_object) {
  const Eigen::Vector3d eye = camera_from_object.inverse().translation();
  const Eigen::Vector3d towards_camera = (eye - directions.target).normalized();
  size_t nearest = 0;
  double best = -2;
  for (size_t i = 0; i < directions.directions.size(); ++i) {
    const double c = directions.directions[i].dot(towards_camera);
    if (c > best) {
      best = c;
      nearest = i;
    }
  }
  return nearest;
}

// The model's surface as the camera sees it with the model at `camera_from_object`: the points
// of the nearest view, moved into the camera frame.
std::vector<Eigen::Vector3f> VisibleSurface(const ModelViews& views, const ViewDirections& directions,
                                            const Eigen::Isometry3d& camera_from_object) {
  const ModelView& view = views.views[NearestView(directions, camera_from_object)];
  return Transformed(view.points, (camera_from_object * view.camera_from_model.inverse()).cast<float>());
}

// One frame's recognition (RecognizeClusters). Clusters are recognised in rounds: a cluster
// that its object explains only in part (touching objects) is split, and the parts go to the
// next round. Each round has three stages, each over the threads: every cluster described;
// all their signatures matched against the catalogue in one pass; then per cluster
// roll-align, keep the best overlaps, ICP, verify, set down.
class FrameRecognition {
 public:
  FrameRecognition(const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
                   const std::vector<RecognitionModel>& models, const RecognitionOptions& options);

  // One hypothesis per recognised cluster or part, best score first.
  absl::StatusOr<std::vector<ObjectHypothesis>> Run();
  void AddTimings(RecognitionTimings& out) const;

 private:
  struct DescribedCluster {
    Cloud::Ptr scene;  // downsampled
    std::unique_ptr<NearestPoints> index;
    std::vector<ViewSignature> signatures;
    size_t first_match = 0;  // where its signatures' matches start in Round::matches
  };
  // One round's clusters of pixels; `owners[c]`: the segmentation's cluster that clusters[c]
  // is (part of).
  struct Round {
    const std::vector<std::vector<int>>& clusters;
    const std::vector<int>& owners;
    std::vector<int> piece_of;  // per pixel: its cluster in this round (when in the frame)
    std::vector<DescribedCluster> described;
    std::vector<SignatureMatches> matches;
  };
  // Per cluster of a round: its best hypothesis, whatever its score.
  using RoundResult = std::vector<absl::StatusOr<std::optional<ObjectHypothesis>>>;
  // A cluster or part recognised, with the part it was split off (-1: a whole cluster). A
  // split is credited to the object it was split from only when the part split off is an
  // object too: a model explaining part of an unknown object (a mug on a box's face) is not
  // judged on that part alone.
  struct Piece {
    ObjectHypothesis h;
    int parent = -1;
    size_t pixels = 0;
    double explained = 0;       // pixels the object explains
    size_t taken_by_parts = 0;  // pixels of parts split off that were accepted as objects
  };

  absl::Status CheckBudget() const;
  RoundResult RecogniseRound(const std::vector<std::vector<int>>& clusters, const std::vector<int>& owners);
  void DescribeClusters(Round& round);
  void MatchClusters(Round& round);
  absl::StatusOr<std::optional<ObjectHypothesis>> RecogniseCluster(const Round& round, size_t c,
                                                                   RecognitionTimings& t) const;
  // The candidate poses of a cluster, each model's best by coarse overlap first.
  std::vector<Candidate> RankedCandidates(const Round& round, size_t c) const;
  // `best` set down in the nearest stable poses of its model, if one fits as well.
  absl::Status SetDown(const DescribedCluster& d, const TablePlane& support, const OwnPixels& own,
                       size_t best_view, const Eigen::Isometry3f& best_scene_from_view,
                       ObjectHypothesis& best) const;
  // A cluster without a confident answer searched in the probable stable poses of the models
  // among its candidates; `best` replaced if a pose found scores higher.
  absl::Status SearchStablePoses(const DescribedCluster& d, const TablePlane& support, const OwnPixels& own,
                                 const std::vector<Candidate>& candidates, ObjectHypothesis& best) const;
  // `view` moved by `scene_from_view` is the aligned view, checked when the camera is unknown.
  Verification Verify(int model, const NearestPoints& cluster, const TablePlane& plane, const ModelView& view,
                      const Eigen::Isometry3f& scene_from_view, const OwnPixels& own) const;
  // `start` slid along the table (normal) until its seen surface's centroid is over the cluster's.
  Eigen::Isometry3d CentredOver(int model, const Eigen::Vector3d& cluster_centroid, const Eigen::Vector3d& normal,
                                Eigen::Isometry3d start) const;
  // The lowest point of the model at `camera_from_object` over `support` (negative: below).
  float LowestOver(const TablePlane& support, int model, const Eigen::Isometry3d& camera_from_object) const;
  float LowestOverSupport(const ObjectHypothesis& h) const {
    return LowestOver(segmentation_.SupportOf(h.cluster), h.model, h.camera_from_object);
  }
  bool SeenWhole(const std::vector<Eigen::Vector3f>& surface) const;
  bool InImage(const Eigen::Vector3f& point_in_camera) const;  // false when the camera is unknown
  // Up to `max_points` of the view's points (for ICP or an overlap check from `scene_from_view`):
  // those the camera would see inside the image (the cluster has nothing beyond its border).
  // None when less than half of them are: a pose mostly out of sight is not judged (of
  // clutter or furniture cut by the border some model can be made to fit what is seen).
  std::vector<Eigen::Vector3f> PointsInImage(const ModelView& view, const Eigen::Isometry3f& scene_from_view,
                                             size_t max_points) const;

  const OrganizedCloud& cloud_;
  const SceneSegmentation& segmentation_;
  const std::vector<RecognitionModel>& models_;
  const RecognitionOptions& options_;
  const int kind_;
  const int threads_;
  // With the camera known, a hypothesis is checked against the frame (free space included);
  // without it (a bare cloud), only against the cluster's points.
  const bool in_frame_;
  // Segmentations made by hand may carry no per-pixel labels.
  const bool labelled_;
  std::vector<uint8_t> support_pixels_;  // per pixel: on a supporting surface
  std::vector<ViewDirections> directions_;
  FrameVerificationOptions frame_check_;
  std::vector<RecognitionTimings> per_thread_;
  // Points of each model's surface (model frame) and their principal axes, made when first
  // needed, by any thread.
  struct ModelShape {
    std::vector<Eigen::Vector3f> samples;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // columns
  };
  const ModelShape& ShapeOf(int model) const;
  mutable std::vector<ModelShape> shapes_;
  mutable std::vector<std::once_flag> shaped_;
  // The stable poses worth searching (SearchStablePoses): the likeliest pose of each group
  // (GroupStablePoses) at least probable_pose_share probable, largest first; made when first
  // needed.
  const std::vector<size_t>& SearchedPosesOf(int model) const;
  mutable std::vector<std::vector<size_t>> searched_poses_;
  mutable std::vector<std::once_flag> poses_grouped_;
};

FrameRecognition::FrameRecognition(const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
                                   const std::vector<RecognitionModel>& models,
                                   const RecognitionOptions& options)
    : cloud_(cloud),
      segmentation_(segmentation),
      models_(models),
      options_(options),
      kind_(static_cast<int>(options.descriptor)),
      threads_(std::max(1, options.threads)),
      in_frame_(cloud.camera.fx_px > 0),
      labelled_(in_frame_ && segmentation.labels.size() == cloud.points.size()),
      support_pixels_(labelled_ ? segmentation.labels.size() : 0),
      per_thread_(threads_),
      shapes_(models.size()),
      shaped_(models.size()),
      searched_poses_(models.size()),
      poses_grouped_(models.size()) {
  for (size_t i = 0; i < support_pixels_.size(); ++i) support_pixels_[i] = segmentation.labels[i] == 0;
  for (const RecognitionModel& m : models) directions_.push_back(DirectionsOf(*m.views));
  frame_check_.inlier_m = options.inlier_distance_m;
  frame_check_.rmse = false;  // measured for the answers only (RecogniseCluster)
}

absl::Status FrameRecognition::CheckBudget() const {
  if (options_.cancelled && options_.cancelled()) return absl::CancelledError("recognition cancelled");
  if (options_.deadline && std::chrono::steady_clock::now() > *options_.deadline) {
    return absl::DeadlineExceededError("recognition ran out of its deadline");
  }
  return absl::OkStatus();
}

Verification FrameRecognition::Verify(int model, const NearestPoints& cluster, const TablePlane& plane,
                                      const ModelView& view, const Eigen::Isometry3f& scene_from_view,
                                      const OwnPixels& own) const {
  const Eigen::Isometry3d camera_from_object = scene_from_view.cast<double>() * view.camera_from_model;
  if (!in_frame_) {
    return VerifyAlignment(cluster, Transformed(view.points, scene_from_view), options_.inlier_distance_m);
  }
  SupportSurface support;
  support.pixels = &support_pixels_;
  support.normal = plane.normal;
  support.offset_m = plane.offset_m;
  const FrameVerification f = VerifyInFrame(
      cloud_, cluster, VisibleSurface(*models_[model].views, directions_[model], camera_from_object),
      frame_check_, labelled_ ? &support : nullptr, own.piece_of != nullptr ? &own : nullptr);
  return {f.score, f.rmse_m, f.precision, f.recall};
}

FrameRecognition::RoundResult FrameRecognition::RecogniseRound(const std::vector<std::vector<int>>& clusters,
                                                               const std::vector<int>& owners) {
  Round round{clusters, owners, {}, {}, {}};
  if (in_frame_) {
    round.piece_of.assign(cloud_.points.size(), -1);
    for (size_t c = 0; c < clusters.size(); ++c) {
      for (const int pixel : clusters[c]) round.piece_of[pixel] = static_cast<int>(c);
    }
  }
  DescribeClusters(round);
  if (absl::Status budget = CheckBudget(); !budget.ok()) return RoundResult(clusters.size(), budget);
  MatchClusters(round);
  RoundResult found(clusters.size(), std::optional<ObjectHypothesis>());
  // Largest first: the threads take the next cluster as they finish, and a large cluster
  // taken last would leave the other thread idle (the work grows with the cluster's points).
  const std::vector<size_t> order = LargestFirst(clusters);
  RunInParallel(clusters.size(), threads_, [&](size_t i, int thread) {
    found[order[i]] = RecogniseCluster(round, order[i], per_thread_[thread]);
  });
  return found;
}

void FrameRecognition::DescribeClusters(Round& round) {
  round.described.resize(round.clusters.size());
  const std::vector<size_t> order = LargestFirst(round.clusters);
  RunInParallel(round.clusters.size(), threads_, [&](size_t i, int thread) {
    const size_t c = order[i];
    const auto stage = std::chrono::steady_clock::now();
    std::vector<Eigen::Vector3f> points;
    for (int pixel : round.clusters[c]) points.push_back(cloud_.points[pixel]);
    DescribedCluster& d = round.described[c];
    d.scene = Downsample(ToCloud(points), options_.views.voxel_m);
    std::vector<Eigen::Vector3f> scene_points;
    scene_points.reserve(d.scene->size());
    for (const auto& p : *d.scene) scene_points.emplace_back(p.x, p.y, p.z);
    d.index = std::make_unique<NearestPoints>(std::move(scene_points));
    // Only the descriptor asked for: the cluster is described once per request.
    d.signatures = std::move(Describe(d.scene, options_.views, {options_.descriptor})[kind_]);
    per_thread_[thread].describe_s += SecondsSince(stage);
  });
}

void FrameRecognition::MatchClusters(Round& round) {
  const auto stage = std::chrono::steady_clock::now();
  std::vector<const ViewSignature*> all_signatures;
  for (DescribedCluster& d : round.described) {
    d.first_match = all_signatures.size();
    for (const ViewSignature& signature : d.signatures) all_signatures.push_back(&signature);
  }
  round.matches.resize(all_signatures.size());
  // Each thread matches a share of the signatures, reading the catalogue once.
  const size_t share = (all_signatures.size() + threads_ - 1) / threads_;
  RunInParallel(static_cast<size_t>(threads_), threads_, [&](size_t part, int) {
    const size_t begin = std::min(all_signatures.size(), part * share);
    const size_t end = std::min(all_signatures.size(), begin + share);
    if (begin == end) return;
    std::vector<SignatureMatches> found =
        MatchSignatures({all_signatures.begin() + begin, all_signatures.begin() + end}, models_, kind_,
                        static_cast<size_t>(std::max(options_.k_neighbours, 1)),
                        static_cast<size_t>(std::max(options_.k_neighbours, 1) + std::max(options_.max_other_models, 0)),
                        options_.max_other_models > 0 ? options_.other_model_distance_ratio : 0.0);
    std::move(found.begin(), found.end(), round.matches.begin() + begin);
  });
  per_thread_[0].match_s += SecondsSince(stage);
}

std::vector<Candidate> FrameRecognition::RankedCandidates(const Round& round, size_t c) const {
  const DescribedCluster& d = round.described[c];
  const NearestPoints& scene_index = *d.index;
  std::vector<Candidate> candidates;
  for (size_t si = 0; si < d.signatures.size(); ++si) {
    const ViewSignature& signature = d.signatures[si];
    const SignatureMatches& matched = round.matches[d.first_match + si];
    if (matched.nearest.empty()) continue;
    // The k nearest over all models, and the nearest views of a few other models: a similar
    // model (a bottle's lower half looks like a can) can fill all k places, and the coarse
    // overlap below, not the histogram distance, should decide between them.
    std::vector<Neighbour> chosen = matched.nearest;
    std::vector<char> has_model(models_.size(), 0);
    for (const Neighbour& n : chosen) has_model[n.model] = 1;
    int others = 0;
    for (const Neighbour& n : matched.nearest_of_model) {
      if (others >= options_.max_other_models) break;
      if (has_model[n.model] || n.distance > options_.other_model_distance_ratio * chosen[0].distance) {
        continue;
      }
      chosen.push_back(n);
      ++others;
    }
    for (const Neighbour& neighbour : chosen) {
      const ModelView& view = models_[neighbour.model].views->views[neighbour.view];
      const std::vector<Eigen::Vector3f> probe = Subsample(view.points, 100);
      const std::vector<Eigen::Vector3f> coarse_points = Subsample(probe, options_.coarse_icp_points);
      for (const Eigen::Isometry3f& roll :
           RollAlignments(d.scene, signature, view, view.signatures[kind_][neighbour.signature])) {
        Candidate candidate{neighbour.model, neighbour.view, roll, 0};
        // A few coarse ICP steps first: the roll-aligned pose sits only where the centroids
        // say, and a large or partly hidden object's right view overlaps little from there.
        if (options_.coarse_icp_iterations > 0) {
          IcpOptions coarse;
          coarse.iterations = options_.coarse_icp_iterations;
          coarse.max_distance_m = 0.03f;
          const IcpResult r = AlignIcp(coarse_points, scene_index, roll, coarse);
          if (r.converged) candidate.scene_from_view = r.target_from_source;
        }
        candidate.overlap = Overlap(probe, candidate.scene_from_view, scene_index);
        candidates.push_back(candidate);
      }
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.overlap > b.overlap; });
  // Each model's best first, then the rest by overlap: the coarse overlap is taken before ICP
  // and is too rough to let one model's views crowd out another's.
  std::vector<char> model_seen(models_.size(), 0);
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

absl::StatusOr<std::optional<ObjectHypothesis>> FrameRecognition::RecogniseCluster(const Round& round, size_t c,
                                                                                  RecognitionTimings& t) const {
  RETURN_IF_ERROR(CheckBudget());
  const DescribedCluster& d = round.described[c];
  if (d.signatures.empty()) return std::optional<ObjectHypothesis>();
  const NearestPoints& scene_index = *d.index;
  const OwnPixels own{in_frame_ ? &round.piece_of : nullptr, static_cast<int>(c)};
  const TablePlane& support = segmentation_.SupportOf(round.owners[c]);
  auto stage = std::chrono::steady_clock::now();
  const std::vector<Candidate> candidates = RankedCandidates(round, c);
  t.match_s += SecondsSince(stage);

  ObjectHypothesis best;
  const Candidate* best_candidate = nullptr;
  Eigen::Isometry3f best_scene_from_view = Eigen::Isometry3f::Identity();
  IcpOptions icp;
  icp.iterations = options_.icp_iterations;
  icp.max_distance_m = 0.02f;
  auto try_candidate = [&](const Candidate& candidate) {
    stage = std::chrono::steady_clock::now();
    ++t.hypotheses;
    const ModelView& view = models_[candidate.model].views->views[candidate.view];
    const IcpResult aligned =
        AlignIcp(Subsample(view.points, options_.icp_points), scene_index, candidate.scene_from_view, icp);
    t.align_s += SecondsSince(stage);
    if (!aligned.converged) return;
    stage = std::chrono::steady_clock::now();
    const Verification v = Verify(candidate.model, scene_index, support, view, aligned.target_from_source, own);
    t.verify_s += SecondsSince(stage);
    if (v.score > best.score) {
      TakeVerification(v, best);
      best.model = candidate.model;
      best.cluster = static_cast<int>(c);
      best.camera_from_object = aligned.target_from_source.cast<double>() * view.camera_from_model;
      best_candidate = &candidate;
      best_scene_from_view = aligned.target_from_source;
    }
  };
  const size_t first_round = std::min<size_t>(options_.max_icp_hypotheses, candidates.size());
  for (size_t i = 0; i < first_round; ++i) {
    RETURN_IF_ERROR(CheckBudget());
    try_candidate(candidates[i]);
  }
  // A second round for the leading model: its next views by overlap (in the first round most
  // models had one try, and one view's coarse pose can be wrong: a mug's handle).
  if (best.model >= 0) {
    const int leader = best.model;
    int extra = 0;
    for (size_t i = first_round; i < candidates.size() && extra < options_.leader_hypotheses; ++i) {
      if (candidates[i].model != leader) continue;
      RETURN_IF_ERROR(CheckBudget());
      try_candidate(candidates[i]);
      ++extra;
    }
  }
  stage = std::chrono::steady_clock::now();
  if (best_candidate != nullptr && !models_[best.model].stable_ups.empty()) {
    RETURN_IF_ERROR(SetDown(d, support, own, best_candidate->view, best_scene_from_view, best));
  }
  t.set_down_s += SecondsSince(stage);
  if (best.score < options_.search_below_score && options_.search_turns > 0) {
    stage = std::chrono::steady_clock::now();
    RETURN_IF_ERROR(SearchStablePoses(d, support, own, candidates, best));
    if (best.model >= 0) best.cluster = static_cast<int>(c);
    t.search_s += SecondsSince(stage);
  }
  if (best.model < 0) return std::optional<ObjectHypothesis>();
  if (in_frame_) {  // as its verification would have measured it
    stage = std::chrono::steady_clock::now();
    best.rmse_m = ExplainedRmse(
        scene_index, VisibleSurface(*models_[best.model].views, directions_[best.model], best.camera_from_object),
        frame_check_);
    t.verify_s += SecondsSince(stage);
  }
  return std::optional<ObjectHypothesis>(best);
}

// Objects on a table rest in stable poses: the best hypothesis is tried set down in the
// nearest ones (turned about its centroid so the pose's up meets the table normal), refined by
// planar ICP so that it stays in the pose it was set down in (a round body would otherwise
// roll off it under ICP). The nearest is also turned about the table normal: an elongated body
// lying on its side (a bottle) fits its near half either way round, and a mug's handle may be
// on any side. A hypothesis that is not confident is tried in every probable pose too.
absl::Status FrameRecognition::SetDown(const DescribedCluster& d, const TablePlane& support,
                                       const OwnPixels& own, size_t best_view,
                                       const Eigen::Isometry3f& best_scene_from_view,
                                       ObjectHypothesis& best) const {
  const RecognitionModel& model = models_[best.model];
  const std::vector<Eigen::Vector3f> placed =
      Transformed(model.views->views[best_view].points, best_scene_from_view);
  const Eigen::Vector3d pivot = Centroid(placed);
  const Eigen::Vector3d cluster_centroid = Centroid(d.index->points());
  const Eigen::Vector3d normal = support.normal.cast<double>();
  // A pose sunk into the table is wrong however well it fits (a mug tilted by 50 degrees
  // explains its visible side): then the nearest stable poses are tried however far, set onto
  // the table, and the physical one wins if it is one.
  const bool sunk = LowestOver(support, best.model, best.camera_from_object) < -options_.max_sink_m;
  // Sunk, it is not trusted either: the three nearest poses may all be rare ones (a lying mug
  // fitted with its hidden handle down into the table is nearest to the tilted poses on its
  // rim), so the probable ones are tried too.
  const bool confident = !sunk && best.score >= options_.confident_score;
  struct Pose {
    size_t index;
    double angle;          // between its up and the table normal, at the best hypothesis
    Eigen::Vector3d seen;  // its up in the camera frame, at the best hypothesis
    bool near = false;     // one of the three nearest: set down from where the best is
    bool turned = false;   // tried turned about the normal too (the nearest; probable ones)
  };
  std::vector<Pose> poses;
  for (size_t i = 0; i < model.stable_ups.size(); ++i) {
    const Eigen::Vector3d seen = best.camera_from_object.linear() * model.stable_ups[i].normalized();
    const double angle = std::acos(std::clamp(seen.dot(normal), -1.0, 1.0));
    const bool probable = !confident && i < model.stable_probabilities.size() &&
                          model.stable_probabilities[i] >= options_.probable_pose_share;
    poses.push_back({i, angle, seen, sunk || angle < 45.0 * M_PI / 180, probable});
  }
  std::stable_sort(poses.begin(), poses.end(), [](const Pose& a, const Pose& b) {
    return a.near != b.near ? a.near : a.angle < b.angle;
  });
  for (size_t i = 0; i < poses.size(); ++i) {
    poses[i].near = poses[i].near && i < 3;
    poses[i].turned = poses[i].turned || (i == 0 && poses[i].near);
  }
  auto centred = [&](const Eigen::Isometry3d& start) {
    return CentredOver(best.model, cluster_centroid, normal, start);
  };
  std::vector<Eigen::Isometry3d> starts;  // camera_from_object to start planar ICP from
  const RoundAxes& round = model.views->round;
  std::vector<double> heights_started;  // of the round axis along the started poses' ups
  for (const Pose& pose : poses) {
    if (!pose.near && !pose.turned) continue;
    // Poses whose ups lie alike about a round axis (a can's sides) set it down alike.
    if (round.axes.size() == 1) {
      const double height = round.axes[0].dot(model.stable_ups[pose.index].normalized());
      if (std::any_of(heights_started.begin(), heights_started.end(),
                      [&](double h) { return std::abs(h - height) < 0.05; })) {
        continue;
      }
      heights_started.push_back(height);
    }
    Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
    turn.linear() = Eigen::Quaterniond::FromTwoVectors(pose.seen, normal).toRotationMatrix();
    turn.translation() = pivot - turn.linear() * pivot;
    Eigen::Isometry3d start = turn * best.camera_from_object;
    // Far turns onto the table: planar ICP does not move across it.
    if (sunk || !pose.near) {
      start.pretranslate(-static_cast<double>(LowestOver(support, best.model, start)) * normal);
    }
    if (!pose.near) start = centred(start);
    starts.push_back(start);
    // A ball set down in any pose, a can turned about its axis, show the same surface again:
    // instead of the turns, one more start centred over the cluster (ICP from there finds
    // a slightly better fit now and then).
    if (round.Everywhere() || (pose.turned && round.About(model.stable_ups[pose.index]))) {
      starts.push_back(centred(start));
      if (round.Everywhere()) break;
      continue;
    }
    if (!pose.turned) continue;
    for (int k = 1; k < options_.set_down_turns; ++k) {  // turned about the normal
      Eigen::Isometry3d about = Eigen::Isometry3d::Identity();
      about.linear() = Eigen::AngleAxisd(2 * M_PI * k / options_.set_down_turns, normal).toRotationMatrix();
      about.translation() = pivot - about.linear() * pivot;
      starts.push_back(centred(about * start));
    }
  }
  const double physical_slack = 0.03;
  IcpOptions planar;
  planar.iterations = options_.icp_iterations;
  planar.max_distance_m = 0.01f;
  planar.plane_normal = support.normal;
  ObjectHypothesis settled = best;
  settled.score = -1;
  for (const Eigen::Isometry3d& start : starts) {
    RETURN_IF_ERROR(CheckBudget());
    // ICP from the surface the camera would see in this pose, not the matched view's.
    const ModelView& view = model.views->views[NearestView(directions_[best.model], start)];
    const IcpResult aligned = AlignIcp(Subsample(view.points, options_.icp_points), *d.index,
                                       (start * view.camera_from_model.inverse()).cast<float>(), planar);
    if (!aligned.converged) continue;
    const Verification v = Verify(best.model, *d.index, support, view, aligned.target_from_source, own);
    if (v.score > settled.score) {
      TakeVerification(v, settled);
      settled.camera_from_object = aligned.target_from_source.cast<double>() * view.camera_from_model;
    }
  }
  // Sunk though it fits: often a hidden part goes into the table (a tilted mug seen well, its
  // handle turned down behind it). Turned about the model's principal axes through its centre
  // the seen surface mostly stays where it is; free ICP from there, kept only if it stays out of
  // the table, and only if clearly better than a stable pose (the handle, hidden, may be
  // anywhere that does not sink: resting on it is what a lying mug does).
  ObjectHypothesis turned = settled;
  if (sunk) {
    const ModelShape& shape = ShapeOf(best.model);
    IcpOptions free_icp;
    free_icp.iterations = options_.icp_iterations;
    free_icp.max_distance_m = 0.01f;
    for (int axis = 0; axis < 3; ++axis) {
      if (model.views->round.About(shape.axes.col(axis))) continue;
      for (int k = 1; k < options_.sunk_turns; ++k) {
        RETURN_IF_ERROR(CheckBudget());
        Eigen::Isometry3d about = Eigen::Isometry3d::Identity();
        about.linear() = Eigen::AngleAxisd(2 * M_PI * k / options_.sunk_turns, shape.axes.col(axis)).toRotationMatrix();
        about.translation() = shape.centroid - about.linear() * shape.centroid;
        const Eigen::Isometry3d start = best.camera_from_object * about;
        const ModelView& view = model.views->views[NearestView(directions_[best.model], start)];
        const IcpResult aligned = AlignIcp(Subsample(view.points, options_.icp_points), *d.index,
                                           (start * view.camera_from_model.inverse()).cast<float>(), free_icp);
        if (!aligned.converged) continue;
        const Eigen::Isometry3d camera_from_object = aligned.target_from_source.cast<double>() * view.camera_from_model;
        if (LowestOver(support, best.model, camera_from_object) < -options_.max_sink_m) continue;
        const Verification v = Verify(best.model, *d.index, support, view, aligned.target_from_source, own);
        if (v.score > turned.score) {
          TakeVerification(v, turned);
          turned.camera_from_object = camera_from_object;
        }
      }
    }
  }
  if (turned.score > settled.score + physical_slack) settled = turned;
  const bool settled_physical = settled.score >= 0 &&
      LowestOver(support, best.model, settled.camera_from_object) >= -options_.max_sink_m;
  if (settled.score >= best.score - physical_slack || (sunk && settled_physical)) best = settled;
  return absl::OkStatus();
}

// The candidates' views come from the descriptors' k nearest, and those can all miss the
// object's side: a lying mug seen from its handle's side matches the can's and the bottle's
// views, and ICP from a view 30 degrees off stops short of the true pose, which then scores
// 0.97-1.0 where the answer scored 0.75-0.93. So an unconfident cluster is searched in the
// stable poses themselves: each probable pose of each candidate model, stood on the table under
// the cluster, turned about the normal in `search_turns` steps, a few coarse planar ICP steps,
// and the model's best by overlap refined and verified.
absl::Status FrameRecognition::SearchStablePoses(const DescribedCluster& d, const TablePlane& support,
                                                 const OwnPixels& own, const std::vector<Candidate>& candidates,
                                                 ObjectHypothesis& best) const {
  const Eigen::Vector3d cluster_centroid = Centroid(d.index->points());
  const Eigen::Vector3d normal = support.normal.cast<double>();
  std::vector<char> searched(models_.size(), 0);
  int models_searched = 0;
  IcpOptions coarse;
  coarse.iterations = options_.coarse_icp_iterations;
  coarse.max_distance_m = 0.03f;
  coarse.plane_normal = support.normal;
  IcpOptions planar;
  planar.iterations = options_.icp_iterations;
  planar.max_distance_m = 0.02f;
  planar.plane_normal = support.normal;
  for (const Candidate& candidate : candidates) {
    const int m = candidate.model;
    if (searched[m] || models_searched >= options_.search_models) continue;
    searched[m] = 1;
    ++models_searched;
    const RecognitionModel& model = models_[m];
    const ModelShape& shape = ShapeOf(m);
    struct Start {
      double overlap;
      Eigen::Isometry3d camera_from_object;
    };
    std::vector<Start> starts;
    const RoundAxes& round = model.views->round;
    const std::vector<size_t>& searched_poses = SearchedPosesOf(m);
    for (const size_t i : searched_poses) {
      RETURN_IF_ERROR(CheckBudget());
      if (round.Everywhere() && i != searched_poses.front()) break;  // every pose the same
      const Eigen::Matrix3d upright =
          Eigen::Quaterniond::FromTwoVectors(model.stable_ups[i].normalized(), normal).toRotationMatrix();
      const int turns = round.About(model.stable_ups[i]) ? 1 : options_.search_turns;
      for (int k = 0; k < turns; ++k) {
        Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
        start.linear() = Eigen::AngleAxisd(2 * M_PI * k / options_.search_turns, normal).toRotationMatrix() * upright;
        start.translation() = cluster_centroid - start.linear() * shape.centroid;
        start.pretranslate(-static_cast<double>(LowestOver(support, m, start)) * normal);
        start = CentredOver(m, cluster_centroid, normal, start);
        const ModelView& view = model.views->views[NearestView(directions_[m], start)];
        const Eigen::Isometry3f scene_from_view = (start * view.camera_from_model.inverse()).cast<float>();
        const IcpResult moved =
            AlignIcp(PointsInImage(view, scene_from_view, options_.coarse_icp_points), *d.index, scene_from_view, coarse);
        if (!moved.converged) continue;
        const std::vector<Eigen::Vector3f> probe = PointsInImage(view, moved.target_from_source, 100);
        if (probe.empty()) continue;
        starts.push_back({Overlap(probe, moved.target_from_source, *d.index),
                          moved.target_from_source.cast<double>() * view.camera_from_model});
      }
    }
    const size_t refined = std::min<size_t>(starts.size(), static_cast<size_t>(std::max(options_.search_refined, 0)));
    std::partial_sort(starts.begin(), starts.begin() + refined, starts.end(),
                      [](const Start& a, const Start& b) { return a.overlap > b.overlap; });
    for (size_t i = 0; i < refined; ++i) {
      RETURN_IF_ERROR(CheckBudget());
      const ModelView& view = model.views->views[NearestView(directions_[m], starts[i].camera_from_object)];
      const Eigen::Isometry3f scene_from_view = (starts[i].camera_from_object * view.camera_from_model.inverse()).cast<float>();
      const IcpResult aligned =
          AlignIcp(PointsInImage(view, scene_from_view, options_.icp_points), *d.index, scene_from_view, planar);
      if (!aligned.converged) continue;
      const Verification v = Verify(m, *d.index, support, view, aligned.target_from_source, own);
      if (v.score > best.score && v.score >= options_.search_min_score) {
        TakeVerification(v, best);
        best.model = m;
        best.camera_from_object = aligned.target_from_source.cast<double>() * view.camera_from_model;
      }
    }
  }
  return absl::OkStatus();
}

// Turned about a pivot on the seen side, the model's seen surface leaves the cluster: it is
// slid back along the table until the two centroids meet. Only the surface inside the image
// counts: of an object cut by the image border the cluster holds only the part in it (and as
// the slide moves the cut, it is repeated a few times).
Eigen::Isometry3d FrameRecognition::CentredOver(int model, const Eigen::Vector3d& cluster_centroid,
                                                const Eigen::Vector3d& normal, Eigen::Isometry3d start) const {
  for (int slide = 0; slide < 4; ++slide) {
    const ModelView& view = models_[model].views->views[NearestView(directions_[model], start)];
    const std::vector<Eigen::Vector3f> surface =
        Transformed(view.points, (start * view.camera_from_model.inverse()).cast<float>());
    std::vector<Eigen::Vector3f> in_image;
    for (const Eigen::Vector3f& p : surface) {
      if (InImage(p)) in_image.push_back(p);
    }
    // Hardly any of it inside (a start far off): the whole surface, as nothing better is known.
    const bool cut = in_image.size() >= 10 && in_image.size() < surface.size();
    Eigen::Vector3d shift = cluster_centroid - Centroid(cut ? in_image : surface);
    shift -= shift.dot(normal) * normal;
    start.pretranslate(shift);
    if (!cut || shift.norm() < 0.002) break;
  }
  return start;
}

const FrameRecognition::ModelShape& FrameRecognition::ShapeOf(int model) const {
  ModelShape& shape = shapes_[model];
  std::call_once(shaped_[model], [&] {
    const std::vector<ModelView>& views = models_[model].views->views;
    const size_t step = std::max<size_t>(1, views.size() / 12);
    for (size_t v = 0; v < views.size(); v += step) {
      const std::vector<Eigen::Vector3f> points =
          Transformed(Subsample(views[v].points, 60), views[v].camera_from_model.inverse().cast<float>());
      shape.samples.insert(shape.samples.end(), points.begin(), points.end());
    }
    if (shape.samples.empty()) return;
    shape.centroid = Centroid(shape.samples);
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3f& p : shape.samples) {
      const Eigen::Vector3d q = p.cast<double>() - shape.centroid;
      scatter += q * q.transpose();
    }
    shape.axes = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors();
  });
  return shape;
}

const std::vector<size_t>& FrameRecognition::SearchedPosesOf(int model) const {
  std::call_once(poses_grouped_[model], [&] {
    const RecognitionModel& m = models_[model];
    std::vector<StablePoseGroup> grouped;  // only when the catalogue did not group them
    if (!m.stable_pose_groups) grouped = GroupStablePoses(m.stable_ups, m.stable_probabilities);
    for (const StablePoseGroup& group : m.stable_pose_groups ? *m.stable_pose_groups : grouped) {
      if (group.share >= options_.probable_pose_share) searched_poses_[model].push_back(group.likeliest);
    }
  });
  return searched_poses_[model];
}

float FrameRecognition::LowestOver(const TablePlane& support, int model,
                                   const Eigen::Isometry3d& camera_from_object) const {
  float lowest = std::numeric_limits<float>::max();
  const Eigen::Isometry3f placed = camera_from_object.cast<float>();
  for (const Eigen::Vector3f& p : ShapeOf(model).samples) {
    lowest = std::min(lowest, support.SignedDistance(placed * p));
  }
  return lowest;
}

bool FrameRecognition::InImage(const Eigen::Vector3f& p) const {
  if (!in_frame_ || p.z() <= 0) return false;
  const CameraModel& camera = cloud_.camera;  // lens distortion ignored: a border test
  const double x = camera.fx_px * p.x() / p.z() + camera.cx_px, y = camera.fy_px * p.y() / p.z() + camera.cy_px;
  return x >= 0 && y >= 0 && x < camera.width_px && y < camera.height_px;
}

std::vector<Eigen::Vector3f> FrameRecognition::PointsInImage(const ModelView& view,
                                                             const Eigen::Isometry3f& scene_from_view,
                                                             size_t max_points) const {
  std::vector<Eigen::Vector3f> source = Subsample(view.points, max_points);
  if (!in_frame_) return source;
  std::vector<Eigen::Vector3f> inside;
  for (const Eigen::Vector3f& p : source) {
    if (InImage(scene_from_view * p)) inside.push_back(p);
  }
  if (2 * inside.size() < source.size()) inside.clear();
  return inside;
}

// Objects cut by the image border are not split, nor split off: part of them is not judged,
// and furniture at the border was tiled with small models. `surface`: the model's surface
// seen from the camera.
bool FrameRecognition::SeenWhole(const std::vector<Eigen::Vector3f>& surface) const {
  if (!in_frame_) return true;
  size_t inside = 0;
  for (const Eigen::Vector3f& p : surface) inside += InImage(p);
  return static_cast<double>(inside) >= 0.95 * static_cast<double>(surface.size());
}

// Touching objects make one cluster, which the first object found explains only in part. When
// the frame supports that object well, the cluster's points it does not explain are clustered
// again and each part big enough is recognised in the next round; the first object is then
// judged on what is left of the cluster for it.
absl::StatusOr<std::vector<ObjectHypothesis>> FrameRecognition::Run() {
  std::vector<Piece> pieces;
  std::vector<std::vector<int>> pending = segmentation_.clusters;
  std::vector<int> owner(pending.size());  // the segmentation's cluster
  for (size_t c = 0; c < owner.size(); ++c) owner[c] = static_cast<int>(c);
  std::vector<int> parent_piece(pending.size(), -1);
  for (int round = 0; !pending.empty(); ++round) {
    RoundResult found = RecogniseRound(pending, owner);
    std::vector<std::vector<int>> next;
    std::vector<int> next_owner, next_parent;
    for (size_t c = 0; c < pending.size(); ++c) {
      if (!found[c].ok()) return found[c].status();
      if (!found[c]->has_value()) continue;
      Piece piece;
      piece.h = **found[c];
      piece.h.cluster = owner[c];
      piece.parent = parent_piece[c];
      piece.pixels = pending[c].size();
      piece.explained = piece.h.cluster_explained * static_cast<double>(piece.pixels);
      const ObjectHypothesis& h = piece.h;
      if (h.model_support < options_.min_model_support) continue;
      const bool wants_split =
          h.cluster_explained < options_.split_below_explained && round < options_.max_split_rounds;
      const float lowest = LowestOverSupport(h);
      if (lowest < -options_.max_sink_m) continue;
      // Only objects that stand on the table are split off a cluster or out of one: otherwise
      // a small model tiles a large unknown object (mugs along a box), and pieces of furniture
      // far beyond the table are explained part by part.
      std::vector<Eigen::Vector3f> seen;  // the model's surface seen from the camera
      bool on_table = false;
      if (round > 0 || wants_split) {
        on_table = std::abs(lowest) <= options_.split_resting_m;
        if (on_table) {
          seen = VisibleSurface(*models_[h.model].views, directions_[h.model], h.camera_from_object);
          on_table = SeenWhole(seen);
        }
      }
      if (round > 0 && !on_table) continue;
      if (wants_split && on_table) {
        const NearestPoints surface(std::move(seen));
        const float limit = static_cast<float>(1.5 * options_.inlier_distance_m);
        std::vector<int> unexplained;
        for (const int pixel : pending[c]) {
          if (!surface.AnyWithin(cloud_.points[pixel], limit * limit)) unexplained.push_back(pixel);
        }
        piece.explained = static_cast<double>(piece.pixels - unexplained.size());
        for (std::vector<int>& part : ClusterPixels(cloud_, unexplained, static_cast<float>(options_.split_tolerance_m),
                                                    options_.split_min_pixels)) {
          next.push_back(std::move(part));
          next_owner.push_back(owner[c]);
          next_parent.push_back(static_cast<int>(pieces.size()));
        }
      }
      pieces.push_back(std::move(piece));
    }
    pending = std::move(next);
    owner = std::move(next_owner);
    parent_piece = std::move(next_parent);
  }
  // Parts come after what they were split from: decided last first, each object is judged on
  // its cluster less the parts accepted as objects.
  std::vector<ObjectHypothesis> out;
  for (size_t i = pieces.size(); i-- > 0;) {
    Piece& piece = pieces[i];
    ObjectHypothesis& h = piece.h;
    if (piece.taken_by_parts > 0) {
      const size_t own = piece.pixels - piece.taken_by_parts;
      h.cluster_explained = std::min(1.0, piece.explained / static_cast<double>(own));
      h.score = FScore(h.model_support, h.cluster_explained);
    }
    h.cluster_pixels = static_cast<int>(piece.pixels - piece.taken_by_parts);
    if (h.score < options_.min_score || h.cluster_explained < options_.min_cluster_explained) continue;
    if (piece.parent >= 0) pieces[piece.parent].taken_by_parts += piece.pixels;
    out.push_back(h);
  }
  std::sort(out.begin(), out.end(),
            [](const ObjectHypothesis& a, const ObjectHypothesis& b) { return a.score > b.score; });
  return out;
}

void FrameRecognition::AddTimings(RecognitionTimings& out) const {
  for (const RecognitionTimings& t : per_thread_) {
    out.describe_s += t.describe_s;
    out.match_s += t.match_s;
    out.align_s += t.align_s;
    out.verify_s += t.verify_s;
    out.set_down_s += t.set_down_s;
    out.search_s += t.search_s;
    out.hypotheses += t.hypotheses;
  }
}

}  // namespace

absl::StatusOr<std::vector<ObjectHypothesis>> RecognizeClusters(
    const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
    const std::vector<RecognitionModel>& models, const RecognitionOptions& options,
    RecognitionTimings* timings) {
  for (const RecognitionModel& m : models) {
    if (m.views == nullptr || m.views->views.empty()) {
      return absl::InvalidArgumentError("a model given for recognition has no rendered views");
    }
  }
  FrameRecognition recognition(cloud, segmentation, models, options);
  absl::StatusOr<std::vector<ObjectHypothesis>> found = recognition.Run();
  if (timings != nullptr) recognition.AddTimings(*timings);
  return found;
}

std::vector<StablePoseGroup> GroupStablePoses(const std::vector<Eigen::Vector3d>& stable_ups,
                                              const std::vector<double>& probabilities) {
  const size_t n = std::min(stable_ups.size(), probabilities.size());
  std::vector<Eigen::Vector3d> ups(n);
  for (size_t i = 0; i < n; ++i) ups[i] = stable_ups[i].normalized();
  std::vector<size_t> group(n);
  std::iota(group.begin(), group.end(), size_t{0});
  std::function<size_t(size_t)> root = [&](size_t i) { return group[i] == i ? i : group[i] = root(group[i]); };
  const double near_cos = std::cos(20.0 * M_PI / 180);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      if (ups[i].dot(ups[j]) >= near_cos) group[root(j)] = root(i);
    }
  }
  std::vector<StablePoseGroup> groups(n);
  std::vector<char> used(n, 0);
  for (size_t i = 0; i < n; ++i) {
    StablePoseGroup& g = groups[root(i)];
    g.share += probabilities[i];
    if (!used[root(i)] || probabilities[i] > probabilities[g.likeliest]) g.likeliest = i;
    used[root(i)] = 1;
  }
  std::vector<StablePoseGroup> out;
  for (size_t g = 0; g < n; ++g) {
    if (used[g]) out.push_back(groups[g]);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const StablePoseGroup& a, const StablePoseGroup& b) { return a.share > b.share; });
  return out;
}

std::optional<int> MatchStablePose(const Eigen::Isometry3d& camera_from_object,
                                   const Eigen::Vector3f& table_normal_in_camera,
                                   const std::vector<Eigen::Vector3d>& stable_ups_in_model,
                                   double max_angle_deg) {
  const Eigen::Vector3d up_in_model =
      (camera_from_object.linear().transpose() * table_normal_in_camera.cast<double>()).normalized();
  std::optional<int> best;
  double best_angle = max_angle_deg;
  for (size_t i = 0; i < stable_ups_in_model.size(); ++i) {
    const double c = std::clamp(stable_ups_in_model[i].normalized().dot(up_in_model), -1.0, 1.0);
    const double angle = std::acos(c) * 180 / M_PI;
    if (angle <= best_angle) {
      best_angle = angle;
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace afford
