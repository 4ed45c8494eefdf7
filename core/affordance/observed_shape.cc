#include "core/affordance/observed_shape.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace afford {
namespace {

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  const size_t k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * (values.size() - 1));
  std::nth_element(values.begin(), values.begin() + static_cast<long>(k), values.end());
  return values[k];
}

// Algebraic circle fit (Kasa) of 2D points: centre, radius and the RMS of |r - R| / R.
struct Circle {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double radius = 0;
  double residual = 1;  // relative; 1 when no circle fits
};

Circle FitCircle(const std::vector<Eigen::Vector2d>& p) {
  Circle circle;
  if (p.size() < 5) return circle;
  Eigen::MatrixXd a(p.size(), 3);
  Eigen::VectorXd b(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    a(i, 0) = p[i].x();
    a(i, 1) = p[i].y();
    a(i, 2) = 1;
    b(i) = p[i].squaredNorm();
  }
  const Eigen::Vector3d x = a.colPivHouseholderQr().solve(b);
  circle.centre = Eigen::Vector2d(x(0) / 2, x(1) / 2);
  const double r2 = x(2) + circle.centre.squaredNorm();
  if (!(r2 > 0)) return circle;
  circle.radius = std::sqrt(r2);
  double sum = 0;
  for (const Eigen::Vector2d& q : p) {
    const double d = (q - circle.centre).norm() - circle.radius;
    sum += d * d;
  }
  circle.residual = std::min(1.0, std::sqrt(sum / p.size()) / circle.radius);
  return circle;
}

double Sigmoid(double z) { return 1.0 / (1.0 + std::exp(-z)); }

}  // namespace

ObservedShape MeasureObservedShape(const std::vector<Eigen::Vector3f>& points,
                                   const Eigen::Vector3f& support_normal, float support_offset) {
  ObservedShape shape;
  shape.points = static_cast<int>(points.size());
  if (points.size() < 20) return shape;
  const Eigen::Vector3d up = support_normal.cast<double>().normalized();
  // The support frame: z up, x along the footprint's principal axis.
  std::vector<Eigen::Vector3d> q(points.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points) mean += p.cast<double>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  const Eigen::Matrix3d flatten = Eigen::Matrix3d::Identity() - up * up.transpose();
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector3d v = flatten * (p.cast<double>() - mean);
    scatter += v * v.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Eigen::Vector3d x_axis = flatten * eig.eigenvectors().col(2);
  if (x_axis.norm() < 1e-9) x_axis = flatten * Eigen::Vector3d::UnitX();
  if (x_axis.norm() < 1e-9) x_axis = flatten * Eigen::Vector3d::UnitY();
  x_axis.normalize();
  const Eigen::Vector3d y_axis = up.cross(x_axis);
  std::vector<double> xs, ys, zs;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d p = points[i].cast<double>();
    q[i] = Eigen::Vector3d(x_axis.dot(p - mean), y_axis.dot(p - mean),
                           up.dot(p) + static_cast<double>(support_offset));
    xs.push_back(q[i].x());
    ys.push_back(q[i].y());
    zs.push_back(q[i].z());
  }
  shape.height_m = std::max(0.0, Percentile(zs, 0.98));
  const double x_lo = Percentile(xs, 0.01), x_hi = Percentile(xs, 0.99);
  const double y_lo = Percentile(ys, 0.01), y_hi = Percentile(ys, 0.99);
  shape.length_m = std::max(x_hi - x_lo, y_hi - y_lo);
  shape.width_m = std::min(x_hi - x_lo, y_hi - y_lo);

  // The top view: the highest point in each cell of a grid over the footprint.
  const double cell = std::max(0.005, shape.length_m / 40);
  const int nx = std::max(1, static_cast<int>(std::ceil((x_hi - x_lo) / cell)) + 1);
  const int ny = std::max(1, static_cast<int>(std::ceil((y_hi - y_lo) / cell)) + 1);
  std::vector<double> top(static_cast<size_t>(nx) * ny, -1e9);
  for (const Eigen::Vector3d& p : q) {
    const int ix = static_cast<int>(std::floor((p.x() - x_lo) / cell));
    const int iy = static_cast<int>(std::floor((p.y() - y_lo) / cell));
    if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) continue;
    double& t = top[static_cast<size_t>(iy) * nx + ix];
    t = std::max(t, p.z());
  }
  auto at = [&](int ix, int iy) { return top[static_cast<size_t>(iy) * nx + ix]; };
  auto occupied = [&](int ix, int iy) {
    return ix >= 0 && iy >= 0 && ix < nx && iy < ny && at(ix, iy) > -1e8;
  };
  std::vector<double> tops;
  for (double t : top) {
    if (t > -1e8) tops.push_back(t);
  }
  const int cells = static_cast<int>(tops.size());
  if (cells == 0) return shape;
  shape.top_height_m = Percentile(tops, 0.95);
  const double level_tolerance = std::max(0.01, 0.03 * shape.height_m);
  const double basin_drop = std::max(0.015, 0.15 * shape.height_m);
  int level = 0, basin = 0;
  std::vector<double> basin_depths;
  std::vector<Eigen::Vector2d> outline;
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      if (!occupied(ix, iy)) continue;
      const double t = at(ix, iy);
      if (t >= shape.top_height_m - level_tolerance) ++level;
      if (!occupied(ix - 1, iy) || !occupied(ix + 1, iy) || !occupied(ix, iy - 1) ||
          !occupied(ix, iy + 1)) {
        outline.emplace_back(x_lo + (ix + 0.5) * cell, y_lo + (iy + 0.5) * cell);
      }
      if (t >= shape.top_height_m - basin_drop) continue;
      // A basin cell has rim cells (near the top level) on both sides along x or along y.
      auto rim_along = [&](int dx, int dy) {
        for (int k = 1; k < std::max(nx, ny); ++k) {
          const int cx = ix + k * dx, cy = iy + k * dy;
          if (cx < 0 || cy < 0 || cx >= nx || cy >= ny) return false;
          if (occupied(cx, cy) && at(cx, cy) >= shape.top_height_m - level_tolerance) return true;
        }
        return false;
      };
      if ((rim_along(1, 0) && rim_along(-1, 0)) || (rim_along(0, 1) && rim_along(0, -1))) {
        ++basin;
        basin_depths.push_back(shape.top_height_m - t);
      }
    }
  }
  // A seat: the top view's cells in the seat band that lie level with each other (within 2 cm
  // of their median), as an area; a chair's seat sits below its back, so it is not the top.
  std::vector<double> seat_band;
  for (double t : tops) {
    if (t >= 0.35 && t <= 0.60) seat_band.push_back(t);
  }
  if (!seat_band.empty()) {
    const double seat_level = Percentile(seat_band, 0.5);
    const auto level_with_seat = std::count_if(seat_band.begin(), seat_band.end(), [&](double t) {
      return std::abs(t - seat_level) <= 0.02;
    });
    shape.seat_area_m2 = static_cast<double>(level_with_seat) * cell * cell;
  }
  shape.top_level_share = static_cast<double>(level) / cells;
  shape.top_area_m2 = level * cell * cell;
  shape.basin_share = static_cast<double>(basin) / cells;
  shape.basin_depth_m = basin_depths.empty() ? 0 : Percentile(basin_depths, 0.5);
  shape.outline_roundness = FitCircle(outline).residual;

  // Across the long axis: a lying cylinder's visible surface is an arc tangent to the support.
  std::vector<Eigen::Vector2d> cross(q.size());
  for (size_t i = 0; i < q.size(); ++i) cross[i] = Eigen::Vector2d(q[i].y(), q[i].z());
  const Circle lying = FitCircle(cross);
  shape.lying_roundness = lying.residual;
  shape.lying_tangency =
      lying.radius > 0 ? std::min(1.0, std::abs(lying.centre.y() - lying.radius) / lying.radius)
                       : 1.0;
  shape.lying_radius_ratio =
      shape.height_m > 0 ? std::min(4.0, lying.radius / (shape.height_m / 2)) : 0;
  shape.tipping_rad =
      shape.height_m > 0 ? std::atan2(shape.width_m / 2, shape.height_m / 2) : M_PI / 2;
  return shape;
}

std::array<double, kShapeFeatureCount> ShapeFeatures(const ObservedShape& s) {
  const double h = std::max(s.height_m, 0.005), l = std::max(s.length_m, 0.005),
               w = std::max(s.width_m, 0.005);
  const double seat = (s.top_height_m - 0.47) / 0.12;
  return {std::log(h),
          std::log(l),
          std::log(w),
          std::log(h / l),
          std::log(w / l),
          s.top_level_share,
          std::log(std::max(s.top_area_m2, 1e-5)),
          s.basin_share,
          s.basin_depth_m / h,
          std::log(std::max(s.basin_depth_m, 1e-3)),
          s.outline_roundness,
          s.lying_roundness,
          s.lying_tangency,
          std::abs(std::log(std::max(s.lying_radius_ratio, 0.05))),
          s.tipping_rad,
          std::exp(-seat * seat),
          std::log(std::max(s.seat_area_m2, 1e-4))};
}

ShapeAffordanceModel FitShapeAffordanceModel(const std::vector<ShapeSample>& samples, double l2,
                                             bool balance_classes) {
  ShapeAffordanceModel model;
  const int n = static_cast<int>(samples.size());
  const int d = kShapeFeatureCount;
  Eigen::MatrixXd x(n, d);
  for (int i = 0; i < n; ++i) {
    const auto f = ShapeFeatures(samples[i].shape);
    for (int j = 0; j < d; ++j) x(i, j) = f[j];
  }
  for (int j = 0; j < d; ++j) {
    const double mean = n > 0 ? x.col(j).mean() : 0;
    const double var = n > 1 ? (x.col(j).array() - mean).square().sum() / (n - 1) : 1;
    model.mean[j] = mean;
    model.scale[j] = std::sqrt(var) > 1e-9 ? std::sqrt(var) : 1;
    x.col(j) = (x.col(j).array() - mean) / model.scale[j];
  }
  for (int a = 0; a < kAffordanceCount; ++a) {
    double positive = 0, negative = 0;
    for (const ShapeSample& s : samples) {
      if (s.available[a] == 1) positive += s.weight;
      if (s.available[a] == 0) negative += s.weight;
    }
    if (positive <= 0 || negative <= 0) continue;
    // Weights summing to the number of samples, so that `l2` means the same at any size.
    Eigen::VectorXd weight = Eigen::VectorXd::Zero(n), target = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n; ++i) {
      const int label = samples[i].available[a];
      if (label < 0) continue;
      const double share = balance_classes ? (label == 1 ? 0.5 / positive : 0.5 / negative)
                                           : 1.0 / (positive + negative);
      weight(i) = samples[i].weight * share * n;
      target(i) = label;
    }
    Eigen::VectorXd beta = Eigen::VectorXd::Zero(d + 1);  // weights, then the bias
    for (int iteration = 0; iteration < 50; ++iteration) {
      Eigen::MatrixXd hessian = Eigen::MatrixXd::Zero(d + 1, d + 1);
      Eigen::VectorXd gradient = Eigen::VectorXd::Zero(d + 1);
      for (int i = 0; i < n; ++i) {
        if (weight(i) == 0) continue;
        Eigen::VectorXd xi(d + 1);
        xi << x.row(i).transpose(), 1.0;
        const double p = Sigmoid(xi.dot(beta));
        gradient += weight(i) * (p - target(i)) * xi;
        hessian += weight(i) * p * (1 - p) * xi * xi.transpose();
      }
      for (int j = 0; j < d; ++j) {  // the bias is not shrunk
        gradient(j) += l2 * beta(j);
        hessian(j, j) += l2;
      }
      const Eigen::VectorXd step = hessian.ldlt().solve(gradient);
      beta -= step;
      if (step.norm() < 1e-8) break;
    }
    for (int j = 0; j < d; ++j) model.affordance[a].w[j] = beta(j);
    model.affordance[a].bias = beta(d);
    model.affordance[a].trained = true;
  }
  return model;
}

std::array<double, kAffordanceCount> PredictShapeAffordances(const ShapeAffordanceModel& model,
                                                             const ObservedShape& shape) {
  std::array<double, kAffordanceCount> out;
  out.fill(-1);
  if (shape.points < 20) return out;
  const auto f = ShapeFeatures(shape);
  for (int a = 0; a < kAffordanceCount; ++a) {
    const auto& weights = model.affordance[a];
    if (!weights.trained) continue;
    double z = weights.bias;
    for (int j = 0; j < kShapeFeatureCount; ++j) {
      z += weights.w[j] * (f[j] - model.mean[j]) / model.scale[j];
    }
    out[a] = Sigmoid(z);
  }
  return out;
}

}  // namespace afford
