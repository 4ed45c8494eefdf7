#include "core/recognition/verification.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <utility>

#include "core/geometry/oriented_box.h"

namespace afford {
namespace {

// Pixel coordinates of camera-frame points, with the camera's lens distortion when it has one.
std::vector<Eigen::Vector2f> Project(const CameraModel& camera,
                                     const std::vector<Eigen::Vector3f>& points) {
  std::vector<Eigen::Vector2f> out(points.size());
  if (camera.distortion.empty()) {
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3f& p = points[i];
      out[i] = Eigen::Vector2f(static_cast<float>(camera.fx_px * p.x() / p.z() + camera.cx_px),
                               static_cast<float>(camera.fy_px * p.y() / p.z() + camera.cy_px));
    }
    return out;
  }
  std::vector<cv::Point3f> in(points.size());
  for (size_t i = 0; i < points.size(); ++i) in[i] = {points[i].x(), points[i].y(), points[i].z()};
  std::vector<cv::Point2f> projected;
  const cv::Matx33d k(camera.fx_px, 0, camera.cx_px, 0, camera.fy_px, camera.cy_px, 0, 0, 1);
  cv::projectPoints(in, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, camera.distortion, projected);
  for (size_t i = 0; i < points.size(); ++i) out[i] = {projected[i].x, projected[i].y};
  return out;
}

// Model points in front of the camera (the others cannot be projected).
std::vector<Eigen::Vector3f> InFront(const std::vector<Eigen::Vector3f>& visible_model) {
  std::vector<Eigen::Vector3f> in_front;
  for (const Eigen::Vector3f& p : visible_model) {
    if (p.z() > 0.05f) in_front.push_back(p);
  }
  return in_front;
}

struct Recall {
  double share = 0;
  double rmse_m = 0;  // of the explained points; only when asked
};

// The share of the cluster's points that a model point explains, asked of every stride-th
// (max_recall_points up to twice that: the stride is rounded down).
Recall RecallOf(const NearestPoints& cluster, const NearestPoints& model,
                const FrameVerificationOptions& options, bool with_rmse) {
  const float limit = static_cast<float>(options.inlier_m * options.inlier_m);
  int explained = 0, asked = 0;
  double sum = 0;
  const std::vector<Eigen::Vector3f>& scene = cluster.points();
  const size_t stride = std::max<size_t>(1, scene.size() / std::max(options.max_recall_points, 1));
  for (size_t i = 0; i < scene.size(); i += stride) {
    ++asked;
    if (!with_rmse) {
      explained += model.AnyWithin(scene[i], limit);
      continue;
    }
    float sq = 0;
    if (model.Nearest(scene[i], limit, &sq) >= 0) {
      ++explained;
      sum += sq;
    }
  }
  Recall r;
  r.share = asked > 0 ? static_cast<double>(explained) / asked : 0;
  if (with_rmse)
    r.rmse_m = explained > 0 ? std::sqrt(sum / explained) : std::numeric_limits<double>::infinity();
  return r;
}

}  // namespace

double ExplainedRmse(const NearestPoints& cluster,
                     const std::vector<Eigen::Vector3f>& visible_model,
                     const FrameVerificationOptions& options) {
  if (cluster.points().empty() || visible_model.empty()) return 0;  // as VerifyInFrame
  return RecallOf(cluster, NearestPoints(InFront(visible_model)), options, true).rmse_m;
}

FrameVerification VerifyInFrame(const OrganizedCloud& cloud, const NearestPoints& cluster,
                                const std::vector<Eigen::Vector3f>& visible_model,
                                const FrameVerificationOptions& options,
                                const SupportSurface* support, const OwnPixels* own) {
  FrameVerification v;
  if (cluster.points().empty() || visible_model.empty() || cloud.camera.fx_px <= 0) return v;
  std::vector<Eigen::Vector3f> in_front = InFront(visible_model);
  const std::vector<Eigen::Vector2f> pixels = Project(cloud.camera, in_front);
  const int w = options.window_px;
  for (size_t i = 0; i < in_front.size(); ++i) {
    const int x = static_cast<int>(std::lround(pixels[i].x()));
    const int y = static_cast<int>(std::lround(pixels[i].y()));
    if (x < 0 || y < 0 || x >= cloud.width_px || y >= cloud.height_px) continue;
    const float z = in_front[i].z();
    const float tolerance =
        static_cast<float>(options.depth_tolerance_at_1m) * std::max(1.0f, z * z);
    // Over the window: does any pixel see this depth, and did every pixel that has depth
    // see past it?
    const float height =
        support != nullptr ? support->normal.dot(in_front[i]) + support->offset_m : 0.0f;
    // Inside the surface it stands on: the surface hides it from the camera, but no object can
    // be there.
    if (support != nullptr && height < -support->min_height_m) {
      ++v.violated;
      continue;
    }
    const bool above_support = support != nullptr && height > support->min_height_m;
    bool seen = false, seen_on_support = false, seen_elsewhere = false, all_behind = true,
         any_depth = false;
    for (int dy = -w; dy <= w && !seen; ++dy) {
      for (int dx = -w; dx <= w; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= cloud.width_px || yy >= cloud.height_px) continue;
        const float observed = cloud.At(xx, yy).z();
        if (std::isnan(observed)) continue;
        any_depth = true;
        if (std::abs(observed - z) <= tolerance) {
          const size_t pixel = static_cast<size_t>(yy) * cloud.width_px + xx;
          // Its own pixel: seen, also on a surface others stand on (a table's top).
          if (own != nullptr && (*own->piece_of)[pixel] == own->piece) {
            seen = true;
            break;
          }
          const bool on_support_pixel = support != nullptr && (*support->pixels)[pixel] != 0;
          if (on_support_pixel && above_support) {
            seen_on_support = true;
            continue;
          }
          // Not the object's pixel. (On the surface it stands on, within min_height_m of it, a
          // point is the object's lowest and counts as seen.)
          if (!on_support_pixel && own != nullptr) {
            seen_elsewhere = true;
            continue;
          }
          seen = true;
          break;
        }
        if (observed < z + tolerance) all_behind = false;
      }
    }
    if (seen) {
      ++v.supported;
    } else if (seen_on_support) {
      ++v.on_support;
    } else if (seen_elsewhere) {
      ++v.elsewhere;
    } else if (any_depth && all_behind) {
      ++v.violated;
    } else if (any_depth) {
      ++v.occluded;
    }
  }
  const int judged = v.supported + v.violated + v.on_support + v.elsewhere;
  v.precision = judged > 0 ? static_cast<double>(v.supported) / judged : 0;

  const Recall recall =
      RecallOf(cluster, NearestPoints(std::move(in_front)), options, options.rmse);
  v.recall = recall.share;
  v.rmse_m = recall.rmse_m;
  v.score = FScore(v.precision, v.recall);
  return v;
}

Verification VerifyAlignment(const NearestPoints& scene, const std::vector<Eigen::Vector3f>& model,
                             double inlier_m) {
  Verification v;
  if (scene.points().empty() || model.empty()) return v;
  const float limit = static_cast<float>(inlier_m * inlier_m);
  int model_in = 0;
  for (const Eigen::Vector3f& p : model) {
    if (scene.AnyWithin(p, limit)) ++model_in;
  }
  const NearestPoints model_points(model);
  int scene_in = 0;
  double sum = 0;
  for (const Eigen::Vector3f& p : scene.points()) {
    float sq = 0;
    if (model_points.Nearest(p, limit, &sq) >= 0) {
      ++scene_in;
      sum += sq;
    }
  }
  v.rmse_m = scene_in > 0 ? std::sqrt(sum / scene_in) : std::numeric_limits<double>::infinity();
  const double precision = static_cast<double>(model_in) / model.size();
  const double recall = static_cast<double>(scene_in) / scene.points().size();
  v.score = FScore(precision, recall);
  v.precision = precision;
  v.recall = recall;
  return v;
}

std::vector<Eigen::Vector3f> UnoccludedInFrame(const OrganizedCloud& cloud,
                                               const std::vector<Eigen::Vector3f>& visible_model,
                                               const FrameVerificationOptions& options) {
  std::vector<Eigen::Vector3f> out;
  if (cloud.camera.fx_px <= 0) return out;
  const std::vector<Eigen::Vector3f> in_front = InFront(visible_model);
  const std::vector<Eigen::Vector2f> pixels = Project(cloud.camera, in_front);
  for (size_t i = 0; i < in_front.size(); ++i) {
    const int x = static_cast<int>(std::lround(pixels[i].x()));
    const int y = static_cast<int>(std::lround(pixels[i].y()));
    if (x < 0 || y < 0 || x >= cloud.width_px || y >= cloud.height_px) continue;
    const float observed = cloud.At(x, y).z();
    const float z = in_front[i].z();
    const float tolerance =
        static_cast<float>(options.depth_tolerance_at_1m) * std::max(1.0f, z * z);
    if (!std::isnan(observed) && observed >= z - tolerance) out.push_back(in_front[i]);
  }
  return out;
}

namespace {

// The 2nd to 98th percentile span of the points along `axis`.
double RobustExtent(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& axis) {
  std::vector<double> s;
  s.reserve(points.size());
  for (const Eigen::Vector3f& p : points) s.push_back(axis.dot(p.cast<double>()));
  const size_t low = s.size() * 2 / 100, high = s.size() - 1 - s.size() * 2 / 100;
  std::nth_element(s.begin(), s.begin() + low, s.end());
  const double lo = s[low];
  std::nth_element(s.begin(), s.begin() + high, s.end());
  return s[high] - lo;
}

}  // namespace

double ExtentsMismatch(const std::vector<Eigen::Vector3f>& cluster,
                       const std::vector<Eigen::Vector3f>& visible_model,
                       const Eigen::Vector3f& up) {
  constexpr double kFloorM = 0.01;  // sizes below a centimetre are noise
  constexpr double kNothing = 3;    // |log| of a 20-fold size difference
  if (cluster.empty() || visible_model.empty()) return kNothing;
  const OrientedBox box = BoxOnSupport(cluster, up.cast<double>());
  double worst = 0;
  for (const Eigen::Vector3d& axis : box.axes) {
    const double ratio =
        (RobustExtent(cluster, axis) + kFloorM) / (RobustExtent(visible_model, axis) + kFloorM);
    worst = std::max(worst, std::abs(std::log(ratio)));
  }
  return worst;
}

double FittedScale(const std::vector<Eigen::Vector3f>& cluster,
                   const std::vector<Eigen::Vector3f>& seen_model, float max_distance_m) {
  constexpr int kSteps = 20;
  constexpr size_t kMinPairs = 20;
  if (cluster.size() < kMinPairs || seen_model.size() < kMinPairs) return 1;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& q : seen_model) centre += q.cast<double>();
  centre /= static_cast<double>(seen_model.size());
  double scale = 1;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3f> placed(seen_model.size());
  // Each cluster point's partner (-1: none) in the last step: when a step pairs the points as
  // the one before did, its fit is that step's and so is every later one's, so it stops there.
  std::vector<int> partner, previous;
  for (int step = 0; step < kSteps; ++step) {
    for (size_t i = 0; i < seen_model.size(); ++i) {
      placed[i] = (centre + scale * (seen_model[i].cast<double>() - centre) + shift).cast<float>();
    }
    const NearestPoints surface(placed);
    // Least squares over the pairs (a on the model about its centre, b on the cluster):
    // b = scale * a + shift.
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
    previous.swap(partner);
    partner.resize(cluster.size());
    for (size_t i = 0; i < cluster.size(); ++i) {
      const Eigen::Vector3f& p = cluster[i];
      const int j = surface.Nearest(p, max_distance_m * max_distance_m, nullptr);
      partner[i] = j;
      if (j >= 0)
        pairs.emplace_back(seen_model[j].cast<double>() - centre, p.cast<double>() - centre);
    }
    if (partner == previous) break;
    if (pairs.size() < kMinPairs) return 1;
    Eigen::Vector3d mean_a = Eigen::Vector3d::Zero(), mean_b = Eigen::Vector3d::Zero();
    for (const auto& [a, b] : pairs) {
      mean_a += a;
      mean_b += b;
    }
    mean_a /= static_cast<double>(pairs.size());
    mean_b /= static_cast<double>(pairs.size());
    double along = 0, spread = 0;
    for (const auto& [a, b] : pairs) {
      along += (a - mean_a).dot(b - mean_b);
      spread += (a - mean_a).squaredNorm();
    }
    if (spread <= 0) return 1;
    scale = along / spread;
    shift = mean_b - scale * mean_a;
  }
  return scale;
}

}  // namespace afford
