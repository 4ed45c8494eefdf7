#include "core/recognition/segmentation.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/base/flat_id_set.h"
#include "core/base/status_macros.h"
#include "core/geometry/nearest_points.h"

namespace afford {
namespace {

// Sums of points and their outer products: a least-squares plane without keeping the points.
struct PlaneMoments {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  int count = 0;

  // The upper triangle by hand: Eigen's rankUpdate on a 3 x 3 is a general kernel, and this
  // runs for every inlier of every refit.
  void Add(const Eigen::Vector3f& p) {
    const double x = p.x(), y = p.y(), z = p.z();
    sum += Eigen::Vector3d(x, y, z);
    outer(0, 0) += x * x;
    outer(0, 1) += x * y;
    outer(0, 2) += x * z;
    outer(1, 1) += y * y;
    outer(1, 2) += y * z;
    outer(2, 2) += z * z;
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

// RANSAC: the plane through three of `sample` that most of it lies within `band` of, among
// those `admissible` accepts. Each hypothesis is scored on a fixed subset of the sample (a
// plane holding a share w of the points is told from one holding w - 5% by 2000 points), and
// sampling stops once a better plane is unlikely (counting over every sample point for every
// hypothesis, as PCL's SACSegmentation does, dominates the segmentation's time).
std::optional<TablePlane> SamplePlane(
    const std::vector<Eigen::Vector3f>& sample, float band, int max_iterations, std::mt19937& rng,
    const std::function<bool(const TablePlane&)>& admissible = {}) {
  if (sample.size() < 3) return std::nullopt;
  std::uniform_int_distribution<size_t> pick(0, sample.size() - 1);
  std::vector<Eigen::Vector3f> scoring;
  const size_t scoring_stride = std::max<size_t>(1, sample.size() / 2000);
  for (size_t i = 0; i < sample.size(); i += scoring_stride) scoring.push_back(sample[i]);
  TablePlane best;
  int best_count = 0;
  int needed = max_iterations;
  for (int iteration = 0; iteration < needed; ++iteration) {
    TablePlane candidate;
    if (!PlaneThrough(sample[pick(rng)], sample[pick(rng)], sample[pick(rng)], &candidate)) {
      continue;
    }
    if (admissible && !admissible(candidate)) continue;
    const int count = CountWithin(scoring, candidate, band);
    if (count <= best_count) continue;
    best_count = count;
    best = candidate;
    // Hypotheses for 99% confidence that three inliers were drawn at least once.
    const double share = static_cast<double>(count) / scoring.size();
    const double all_three = share * share * share;
    if (all_three > 1e-9) {
      const double enough = all_three >= 1 ? 1 : std::log(0.01) / std::log(1 - all_three);
      needed = std::min(max_iterations, std::max(iteration + 1, static_cast<int>(enough) + 1));
    }
  }
  if (best_count == 0) return std::nullopt;
  return best;
}

// Least squares on the points within `band` of `plane` (the plane itself when fewer than 3).
TablePlane Refit(const TablePlane& plane, const std::vector<Eigen::Vector3f>& points, float band) {
  PlaneMoments inliers;
  for (const Eigen::Vector3f& p : points) {
    if (std::isfinite(p.z()) && std::abs(plane.SignedDistance(p)) <= band) inliers.Add(p);
  }
  return inliers.count >= 3 ? inliers.Fit() : plane;
}

// A plane's outline: the convex hull of points on it, in coordinates along the plane.
struct PlaneOutline {
  Eigen::Vector3f u, v;
  std::vector<cv::Point2f> hull;

  PlaneOutline(const TablePlane& plane, const std::vector<Eigen::Vector3f>& on_plane)
      : u(plane.normal.unitOrthogonal()), v(plane.normal.cross(u)) {
    std::vector<cv::Point2f> flat;
    flat.reserve(on_plane.size());
    for (const Eigen::Vector3f& p : on_plane) flat.emplace_back(u.dot(p), v.dot(p));
    if (!flat.empty()) cv::convexHull(flat, hull);
  }
  double Area() const { return hull.size() < 3 ? 0 : cv::contourArea(hull); }
  // Whether p lies over the outline or within `margin` of it.
  bool Covers(const Eigen::Vector3f& p, double margin) const {
    return hull.size() >= 3 &&
           cv::pointPolygonTest(hull, cv::Point2f(u.dot(p), v.dot(p)), true) >= -margin;
  }
};

// A distance bound that holds for a point at depth z: `base`, or kNoiseSigmas times the noise
// there (noise_at_1m z^2) where that is larger.
constexpr float kNoiseSigmas = 3;
constexpr int kNoiseRounds = 3;
// Below this sine of the angle between a ray and the plane, a plane pixel's distance to it
// says too little of the depth's error (SceneSegmentation::axial_noise_at_1m).
constexpr float kMinRayIncidence = 0.15f;

float NoiseBand(double base, float noise_at_1m, float z) {
  return std::max(static_cast<float>(base), kNoiseSigmas * noise_at_1m * z * z);
}

// The same bound for a point's distance to a plane seen from `height` above it: a depth error dz
// moves a plane point across the plane by dz height / z.
float PlaneBand(double base, float axial_noise_at_1m, float height, float z) {
  return std::max(static_cast<float>(base), kNoiseSigmas * axial_noise_at_1m * height * z);
}

// The share of a part of furniture that must stand on a raised surface for the part to be an
// object on it (a few of its points may reach past the outline or down to the surface).
constexpr double kStandingShare = 0.9;

// A raised surface inside one cluster (furniture standing on the table or floor) and the
// clusters of the objects standing on it.
struct RaisedSupport {
  TablePlane plane;
  std::vector<int> surface;                // its pixels
  std::vector<std::vector<int>> clusters;  // objects on it, largest first (maybe none)
};

// The largest surface within the tilt limit among `pixels`, if its outline is large enough.
std::optional<RaisedSupport> FindRaisedSurface(const OrganizedCloud& cloud,
                                               const std::vector<int>& pixels,
                                               const TablePlane& table,
                                               const SegmentationOptions& options, uint32_t seed) {
  // Cheap test first: the pixels' footprint on the table must be large enough to hold it.
  std::vector<Eigen::Vector3f> sample;
  const size_t stride = std::max<size_t>(1, pixels.size() / 4000);
  for (size_t n = 0; n < pixels.size(); n += stride) sample.push_back(cloud.points[pixels[n]]);
  const double min_area = options.raised_support_min_area_m2;
  if (PlaneOutline(table, sample).Area() < min_area) return std::nullopt;

  const float band = static_cast<float>(options.plane_distance_m);
  const float min_cos =
      static_cast<float>(std::cos(options.raised_support_max_tilt_deg * M_PI / 180));
  std::mt19937 rng(seed);
  const std::optional<TablePlane> found = SamplePlane(
      sample, band, options.plane_iterations, rng,
      [&](const TablePlane& p) { return std::abs(p.normal.dot(table.normal)) >= min_cos; });
  if (!found) return std::nullopt;
  TablePlane plane = Refit(*found, sample, band);
  std::vector<int> in_band;
  for (const int i : pixels) {
    if (std::abs(plane.SignedDistance(cloud.points[i])) <= band) in_band.push_back(i);
  }
  // One connected surface: other furniture at the same height is not part of it.
  std::vector<std::vector<int>> patches = ClusterPixels(
      cloud, in_band, static_cast<float>(options.cluster_tolerance_m), options.min_cluster_points);
  if (patches.empty()) return std::nullopt;
  RaisedSupport raised;
  raised.surface = std::move(patches[0]);
  std::vector<Eigen::Vector3f> on_surface;
  for (const int i : raised.surface) on_surface.push_back(cloud.points[i]);
  raised.plane = Refit(plane, on_surface, band);
  if (raised.plane.normal.dot(table.normal) < min_cos) return std::nullopt;
  const PlaneOutline outline(raised.plane, on_surface);
  if (outline.Area() < min_area) return std::nullopt;
  // An object on the surface is a part of the cluster that the surface alone connects to the
  // rest: without the surface it stands apart, all of it above the surface and inside its
  // outline by the outline margin. A chair's back rises from its seat too, but at the seat's
  // edge, or joined to the legs below it: it stays part of the chair.
  std::vector<char> on_surface_pixel(cloud.points.size(), 0);
  for (const int i : raised.surface) on_surface_pixel[i] = 1;
  std::vector<int> rest;
  for (const int i : pixels)
    if (!on_surface_pixel[i]) rest.push_back(i);
  for (std::vector<int>& part :
       ClusterPixels(cloud, rest, static_cast<float>(options.cluster_tolerance_m), 1)) {
    size_t standing = 0;      // above the surface and inside its outline by the margin
    std::vector<int> object;  // above it and over its outline, or within the margin of it
    for (const int i : part) {
      const Eigen::Vector3f& p = cloud.points[i];
      if (raised.plane.SignedDistance(p) < options.min_height_m) continue;
      standing += outline.Covers(p, -options.outline_margin_m);
      if (outline.Covers(p, options.outline_margin_m)) object.push_back(i);
    }
    if (standing >= kStandingShare * part.size() &&
        static_cast<int>(object.size()) >= options.min_cluster_points)
      raised.clusters.push_back(std::move(object));
  }
  std::stable_sort(raised.clusters.begin(), raised.clusters.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return raised;
}

// Up to three raised surfaces in one cluster (a desk and the seats of the chairs it touches),
// largest first, each found among the pixels the previous ones did not take; those with
// objects on them.
std::vector<RaisedSupport> FindRaisedSupports(const OrganizedCloud& cloud,
                                              const std::vector<int>& cluster,
                                              const TablePlane& table,
                                              const SegmentationOptions& options, uint32_t seed) {
  std::vector<RaisedSupport> supports;
  std::vector<int> rest = cluster;
  std::vector<char> taken(cloud.points.size(), 0);
  for (uint32_t k = 0; k < 3; ++k) {
    std::optional<RaisedSupport> raised =
        FindRaisedSurface(cloud, rest, table, options, seed + 7919 * k);
    if (!raised) break;
    for (const int i : raised->surface) taken[i] = 1;
    for (const std::vector<int>& objects : raised->clusters) {
      for (const int i : objects) taken[i] = 1;
    }
    rest.erase(std::remove_if(rest.begin(), rest.end(), [&](int i) { return taken[i] != 0; }),
               rest.end());
    if (!raised->clusters.empty()) supports.push_back(std::move(*raised));
  }
  return supports;
}

// Parts of an object that its upper part hides where they join come apart as clusters: a
// chair's legs below the front of its seat, a desk's post under its top. A cluster that hangs
// under a larger one on the same support — its top within `kUnderGap` (or twice the cluster
// tolerance) of the larger one's lowest point, and nearly all of it inside the larger one's
// footprint — is part of it (a mug under a shelf does not reach up to the shelf). Clusters
// with fewer than `min_pixels` left after that are dropped; largest first.
constexpr double kUnderGap = 0.03;
constexpr double kUnderFootprintMargin = 0.05;
constexpr double kUnderShare = 0.9;
constexpr int kMinPartPixels = 20;
std::vector<std::vector<int>> MergeHiddenUnder(const OrganizedCloud& cloud, const TablePlane& plane,
                                               float tolerance, int min_pixels,
                                               std::vector<std::vector<int>> clusters) {
  struct Extent {
    float lowest = std::numeric_limits<float>::max();
    float highest = std::numeric_limits<float>::lowest();
    std::vector<Eigen::Vector3f> sample;
  };
  std::vector<Extent> extents(clusters.size());
  for (size_t c = 0; c < clusters.size(); ++c) {
    const size_t stride = std::max<size_t>(1, clusters[c].size() / 300);
    for (size_t n = 0; n < clusters[c].size(); ++n) {
      const Eigen::Vector3f& p = cloud.points[clusters[c][n]];
      const float h = plane.SignedDistance(p);
      extents[c].lowest = std::min(extents[c].lowest, h);
      extents[c].highest = std::max(extents[c].highest, h);
      if (n % stride == 0) extents[c].sample.push_back(p);
    }
  }
  const float gap = std::max(static_cast<float>(kUnderGap), 2 * tolerance);
  std::vector<int> merged_into(clusters.size(), -1);
  // Clusters come largest first: each smaller one looks for a larger one to hang under.
  for (size_t a = 0; a < clusters.size(); ++a) {
    if (merged_into[a] >= 0 || static_cast<int>(clusters[a].size()) < min_pixels) continue;
    const PlaneOutline footprint(plane, extents[a].sample);
    for (size_t b = a + 1; b < clusters.size(); ++b) {
      if (merged_into[b] >= 0 || std::abs(extents[b].highest - extents[a].lowest) > gap) continue;
      size_t inside = 0;
      for (const Eigen::Vector3f& p : extents[b].sample)
        inside += footprint.Covers(p, kUnderFootprintMargin);
      if (inside >= kUnderShare * extents[b].sample.size()) merged_into[b] = static_cast<int>(a);
    }
  }
  std::vector<std::vector<int>> out;
  std::vector<int> index_of(clusters.size(), -1);
  for (size_t c = 0; c < clusters.size(); ++c) {
    if (merged_into[c] >= 0) continue;
    index_of[c] = static_cast<int>(out.size());
    out.push_back(std::move(clusters[c]));
  }
  for (size_t c = 0; c < clusters.size(); ++c) {
    if (merged_into[c] < 0) continue;
    std::vector<int>& into = out[index_of[merged_into[c]]];
    into.insert(into.end(), clusters[c].begin(), clusters[c].end());
    std::sort(into.begin(), into.end());  // in the given (ascending) order again
  }
  out.erase(std::remove_if(
                out.begin(), out.end(),
                [&](const std::vector<int>& c) { return static_cast<int>(c.size()) < min_pixels; }),
            out.end());
  std::stable_sort(out.begin(), out.end(),
                   [](const auto& x, const auto& y) { return x.size() > y.size(); });
  return out;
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
  std::mt19937 rng(options.seed);
  const std::optional<TablePlane> best = SamplePlane(
      sample, static_cast<float>(options.plane_distance_m), options.plane_iterations, rng);
  if (!best) return absl::FailedPreconditionError("no supporting plane found in the frame");
  const float band = static_cast<float>(options.plane_distance_m);
  TablePlane plane = Refit(*best, sample, band);
  for (int pass = 0; pass < 2; ++pass) plane = Refit(plane, cloud.points, band);
  if (plane.inliers < 0.05 * valid) {
    return absl::FailedPreconditionError(
        absl::StrCat("the largest plane holds ", plane.inliers, " of ", valid,
                     " valid points: no table-like supporting plane"));
  }
  return plane;
}

std::vector<std::vector<int>> ClusterPixels(
    const OrganizedCloud& cloud, const std::vector<int>& pixels, float tolerance_m, int min_pixels,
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
  FlatIdSet voxel_ids(pixels.size());  // flat: no allocation per voxel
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

  // The sensor's noise, measured on the plane: the spread of every 6th pixel's distance to it
  // in x and y, over z^2. Measured within the band it gives itself (a fixed band cuts a far
  // floor's spread short), a few times from the fixed band.
  const int hull_step = 2 * step;
  std::vector<int> sampled;
  for (int y = 0; y < cloud.height_px; y += hull_step) {
    for (int x = 0; x < cloud.width_px; x += hull_step) {
      const int i = y * cloud.width_px + x;
      if (std::isfinite(cloud.points[i].z())) sampled.push_back(i);
    }
  }
  float noise = 0;
  for (int round = 0; round < kNoiseRounds; ++round) {
    std::vector<float> spread;
    for (const int i : sampled) {
      const Eigen::Vector3f& p = cloud.points[i];
      const float h = std::abs(plane.SignedDistance(p));
      if (h <= NoiseBand(options.plane_distance_m, noise, p.z()))
        spread.push_back(h / (p.z() * p.z()));
    }
    if (spread.size() < 100) break;
    std::nth_element(spread.begin(), spread.begin() + spread.size() / 2, spread.end());
    noise = 1.4826f * spread[spread.size() / 2];
  }
  out.depth_noise_at_1m = noise;
  // Along the rays: a depth error dz moves a plane point off the plane by dz |n.p| / z, and
  // |n.p| is the camera's height over the plane, so dz = h z / height. A floor seen at a low
  // angle spreads across itself a third of what the sensor's depth does. Pixels seen nearly
  // along the plane say little about the depth, and are left out.
  const float height = std::abs(plane.offset_m);
  {
    std::vector<float> along;
    for (const int i : sampled) {
      const Eigen::Vector3f& p = cloud.points[i];
      const float h = std::abs(plane.SignedDistance(p));
      if (h > NoiseBand(options.plane_distance_m, noise, p.z())) continue;
      if (height < kMinRayIncidence * p.norm()) continue;
      along.push_back(h / (height * p.z()));
    }
    out.axial_noise_at_1m = noise;
    if (along.size() >= 100) {
      std::nth_element(along.begin(), along.begin() + along.size() / 2, along.end());
      out.axial_noise_at_1m = std::max(noise, 1.4826f * along[along.size() / 2]);
    }
  }
  // A pixel is the plane's within the noise's band, and above the plane beyond it: the larger
  // of the plane's spread (growing with z^2, as it was measured) and the axial noise's spread
  // across the plane (growing with z: z^2 along the ray, times height / z). The spread alone
  // left a near floor's noise above the band (4% of the pixels 1 m away), and the axial
  // noise's alone cut the bottoms off objects lying on a table near a RealSense.
  const auto plane_band = [&](double base, float z) {
    return std::max(NoiseBand(base, noise, z), PlaneBand(base, out.axial_noise_at_1m, height, z));
  };

  // The table's outline (from the sampled pixels: the hull of every inlier pixel is the same up
  // to a few pixels, well inside the outline margin), and the points above the table, in one
  // pass. Both bounds widen with the noise where it exceeds them.
  std::vector<Eigen::Vector3f> table_points;
  std::vector<int> above_pixels;
  for (size_t i = 0; i < pixels; ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!std::isfinite(p.z())) continue;
    const float h = plane.SignedDistance(p);
    if (h >= plane_band(options.min_height_m, p.z()) && h <= options.max_height_m) {
      above_pixels.push_back(static_cast<int>(i));
    }
    if (std::abs(h) > plane_band(options.plane_distance_m, p.z())) continue;
    out.labels[i] = 0;
    const int x = static_cast<int>(i % cloud.width_px), y = static_cast<int>(i / cloud.width_px);
    if (x % hull_step == 0 && y % hull_step == 0) table_points.push_back(p);
  }
  const PlaneOutline outline(plane, table_points);
  // Neighbouring points of one object lie a pixel's footprint apart across the view and the
  // noise apart along it: at the objects' median depth, the cluster tolerance covers three
  // footprints and the noise's bands (a chair's legs at 3 m stay with its seat).
  float tolerance = static_cast<float>(options.cluster_tolerance_m);
  if (!above_pixels.empty() && cloud.camera.fx_px > 0) {
    std::vector<float> depths;
    for (size_t n = 0; n < above_pixels.size(); n += std::max<size_t>(1, above_pixels.size() / 500))
      depths.push_back(cloud.points[above_pixels[n]].z());
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
    const float z = depths[depths.size() / 2];
    tolerance = std::max({tolerance, 3 * z / static_cast<float>(cloud.camera.fx_px),
                          std::sqrt(2.0f) * NoiseBand(0, out.axial_noise_at_1m, z)});
  }

  // Raised surfaces first, in clusters of the points well above the table whether inside its
  // outline or not (seen from above, a desk reaches past the floor the camera sees round it).
  // The objects standing on such a surface are clusters of their own, on it; the furniture,
  // its surface included, is one on the table (or floor) like any other object.
  std::vector<std::pair<std::vector<int>, TablePlane>> clusters;
  std::vector<char> on_raised(pixels, 0);
  {
    std::vector<int> high_pixels;
    for (const int i : above_pixels) {
      if (plane.SignedDistance(cloud.points[i]) >= options.raised_support_min_height_m)
        high_pixels.push_back(i);
    }
    // Coarser than object clusters (furniture is large): twice the tolerance, an eighth of the
    // voxels.
    const std::vector<std::vector<int>> high =
        ClusterPixels(cloud, high_pixels, 2 * tolerance, 4 * options.min_cluster_points);
    for (size_t c = 0; c < high.size(); ++c) {
      std::vector<RaisedSupport> raised = FindRaisedSupports(
          cloud, high[c], plane, options, options.seed + 1 + static_cast<uint32_t>(c));
      for (RaisedSupport& support : raised) {
        ++out.raised_supports;
        for (const int i : support.surface) out.labels[i] = 0;
        for (std::vector<int>& objects : support.clusters) {
          for (const int i : objects) on_raised[i] = 1;
          clusters.emplace_back(std::move(objects), support.plane);
        }
      }
    }
  }
  above_pixels.erase(std::remove_if(above_pixels.begin(), above_pixels.end(),
                                    [&](int i) { return on_raised[i] != 0; }),
                     above_pixels.end());

  // Then the objects on the table: a cluster most of whose points are outside its outline
  // (beyond the margin) is not on it. Decided per cluster, not per point: an object near the
  // table's visible edge reaches past the outline towards the camera (a ball lost 40% of its
  // points), and background cut along the outline left fragments that small models fitted.
  for (std::vector<int>& objects :
       MergeHiddenUnder(cloud, plane, tolerance, options.min_cluster_points,
                        ClusterPixels(cloud, above_pixels, tolerance, kMinPartPixels))) {
    const size_t stride = std::max<size_t>(1, objects.size() / 200);  // 200 points decide
    size_t covered = 0, asked = 0;
    for (size_t n = 0; n < objects.size(); n += stride, ++asked) {
      covered += outline.Covers(cloud.points[objects[n]], options.outline_margin_m);
    }
    if (2 * covered <= asked) continue;
    clusters.emplace_back(std::move(objects), plane);
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
  for (size_t c = 0; c < clusters.size(); ++c) {
    // A raised surface stays labelled a support (for the objects on it) in its furniture's
    // cluster.
    for (const int i : clusters[c].first)
      if (out.labels[i] != 0) out.labels[i] = static_cast<int>(c) + 1;
    out.clusters.push_back(std::move(clusters[c].first));
    out.cluster_supports.push_back(clusters[c].second);
  }
  return out;
}

}  // namespace afford
