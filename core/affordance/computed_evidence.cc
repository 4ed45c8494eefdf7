#include "core/affordance/computed_evidence.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/affordance/fill.h"
#include "core/base/status_macros.h"
#include "core/geometry/convex_hull.h"

namespace afford {
namespace {

// Bump when a measure changes its values.
constexpr int kAlgorithmVersion = 2;
constexpr double kDeg = M_PI / 180;
// Turning steps of the rolling test, and axis tilts and azimuths tried.
constexpr double kTurnStepDeg = 5;
constexpr double kMaxTiltDeg = 30, kTiltStepDeg = 3, kAzimuthStepDeg = 15;
constexpr size_t kMaxRollingVertices = 4096;
// A vessel's cavity reaches down at least this share of its height.
constexpr double kVesselDepthShare = 0.25;
// Liquid is poured in a stream about this wide: an opening seen from above narrower in area
// than its cross-section (a sliver at the lip of a jar on its side) cannot be filled.
constexpr double kPourStreamDiameterM = 0.01;

double Logistic(double x) { return 1 / (1 + std::exp(-x)); }

// The least, over near-horizontal axes through the centre of mass, of the largest change of
// the centre's height (up or down) while turning up to `turn` either way, as a share of its
// height `h0`: rolling keeps the centre level, tipping over an edge does not. Rotating a
// point v (relative to the centre) by t about unit axis a, its height becomes
// v_z cos t + (a x v)_z sin t + a_z (a . v)(1 - cos t).
double RollingHeightChange(const std::vector<Eigen::Vector3d>& hull, const Eigen::Vector3d& centre,
                           double turn_rad, const Eigen::Vector2d& long_axis) {
  const double h0 = centre.z();
  if (h0 <= 0 || hull.empty()) return 1;
  std::vector<double> azimuths = {std::atan2(long_axis.y(), long_axis.x())};
  for (double az = 0; az < 180; az += kAzimuthStepDeg) azimuths.push_back(az * kDeg);
  std::vector<double> cos_t, sin_t;
  for (double t = kTurnStepDeg; t <= turn_rad / kDeg + 1e-9; t += kTurnStepDeg) {
    cos_t.push_back(std::cos(t * kDeg));
    sin_t.push_back(std::sin(t * kDeg));
  }
  const size_t n = hull.size();
  std::vector<double> vz(n), cz(n), az(n);
  double best = 1e9;
  for (double azimuth : azimuths) {
    for (double tilt = -kMaxTiltDeg; tilt <= kMaxTiltDeg + 1e-9; tilt += kTiltStepDeg) {
      const Eigen::Vector3d a(std::cos(tilt * kDeg) * std::cos(azimuth),
                              std::cos(tilt * kDeg) * std::sin(azimuth), std::sin(tilt * kDeg));
      for (size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d v = hull[i] - centre;
        vz[i] = v.z();
        cz[i] = a.cross(v).z();
        az[i] = a.z() * a.dot(v);
      }
      double worst = 0;  // this axis's highest rise so far; stop once it cannot beat `best`
      for (size_t k = 0; k < cos_t.size() && worst < best; ++k) {
        for (double sign : {1.0, -1.0}) {
          double lowest = 0;
          for (size_t i = 0; i < n; ++i) {
            lowest = std::min(lowest,
                              vz[i] * cos_t[k] + sign * cz[i] * sin_t[k] + az[i] * (1 - cos_t[k]));
          }
          worst = std::max(worst, std::abs(-lowest - h0) / h0);
        }
      }
      best = std::min(best, worst);
    }
  }
  return std::max(0.0, best);
}

// The highest surface over each column of the grid and whether it is level there.
struct TopSurface {
  std::vector<double> height;  // -1: nothing over the column
  std::vector<uint8_t> level;
};

TopSurface RasteriseTop(const std::vector<Eigen::Vector3d>& v,
                        const std::vector<Eigen::Vector3i>& faces, const VoxelGrid& grid,
                        double level_cos) {
  const int nx = grid.nx(), ny = grid.ny();
  TopSurface top{std::vector<double>(static_cast<size_t>(nx * ny), -1),
                 std::vector<uint8_t>(static_cast<size_t>(nx * ny), 0)};
  const double h = grid.voxel_m();
  const Eigen::Vector3d origin = grid.Centre(0, 0, 0) - Eigen::Vector3d::Constant(0.5 * h);
  for (const Eigen::Vector3i& f : faces) {
    const Eigen::Vector3d a = v[f[0]], b = v[f[1]], c = v[f[2]];
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    const double det = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (std::abs(det) < 1e-18 || normal.norm() == 0) continue;  // seen edge-on from above
    const bool is_level = std::abs(normal.z()) / normal.norm() >= level_cos;
    const int x0 = std::max(
        0, static_cast<int>(std::floor((std::min({a.x(), b.x(), c.x()}) - origin.x()) / h - 0.5)));
    const int x1 = std::min(
        nx - 1,
        static_cast<int>(std::ceil((std::max({a.x(), b.x(), c.x()}) - origin.x()) / h - 0.5)));
    const int y0 = std::max(
        0, static_cast<int>(std::floor((std::min({a.y(), b.y(), c.y()}) - origin.y()) / h - 0.5)));
    const int y1 = std::min(
        ny - 1,
        static_cast<int>(std::ceil((std::max({a.y(), b.y(), c.y()}) - origin.y()) / h - 0.5)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double px = origin.x() + (x + 0.5) * h - a.x(),
                     py = origin.y() + (y + 0.5) * h - a.y();
        const double s = (px * (c - a).y() - py * (c - a).x()) / det;
        const double t = ((b - a).x() * py - (b - a).y() * px) / det;
        if (s < 0 || t < 0 || s + t > 1) continue;
        const double z = a.z() + s * (b - a).z() + t * (c - a).z();
        const int i = y * nx + x;
        if (z > top.height[i]) {
          top.height[i] = z;
          top.level[i] = is_level;
        }
      }
    }
  }
  return top;
}

// The best load disc on the level top regions: per region cell, the largest disc of the
// region centred there (distance transform), kept where the centre lies over the support.
struct LoadDiscs {
  double stack_score = -1e9, stack_diameter = 0, stack_height = 0;
  double seat_score = -1e9, seat_diameter = 0, seat_height = 0;
};

LoadDiscs FindLoadDiscs(const TopSurface& top, const std::vector<uint8_t>& cavity_column,
                        const VoxelGrid& grid, const std::vector<Eigen::Vector2d>& support,
                        const EvidenceOptions& o) {
  const int nx = grid.nx(), ny = grid.ny();
  const double h = grid.voxel_m();
  std::vector<int> region(static_cast<size_t>(nx * ny), -1);
  int regions = 0;
  LoadDiscs best;
  for (int start = 0; start < nx * ny; ++start) {
    if (region[start] >= 0 || !top.level[start] || cavity_column[start]) continue;
    // Grow one region: level cells whose heights step by at most a voxel.
    std::vector<int> cells = {start};
    region[start] = regions;
    for (size_t k = 0; k < cells.size(); ++k) {
      const int i = cells[k], x = i % nx, y = i / nx;
      const int next[4] = {x > 0 ? i - 1 : -1, x + 1 < nx ? i + 1 : -1, y > 0 ? i - nx : -1,
                           y + 1 < ny ? i + nx : -1};
      for (int j : next) {
        if (j < 0 || region[j] >= 0 || !top.level[j] || cavity_column[j]) continue;
        if (std::abs(top.height[j] - top.height[i]) > h) continue;
        region[j] = regions;
        cells.push_back(j);
      }
    }
    cv::Mat mask(ny + 2, nx + 2, CV_8U, cv::Scalar(0));
    for (int i : cells) mask.at<uint8_t>(i / nx + 1, i % nx + 1) = 255;
    cv::Mat distance;
    cv::distanceTransform(mask, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    for (int i : cells) {
      const int x = i % nx, y = i / nx;
      const Eigen::Vector3d centre = grid.Centre(x, y, 0);
      if (support.size() < 3 || SignedDistanceInside(support, centre.head<2>()) < 0) continue;
      const double diameter = 2 * std::max(0.0, distance.at<float>(y + 1, x + 1) - 0.5) * h;
      const double z = top.height[i];
      const double stack = (diameter - o.min_stack_diameter_m) / (2 * h);
      if (stack > best.stack_score) {
        best.stack_score = stack;
        best.stack_diameter = diameter;
        best.stack_height = z;
      }
      const double seat = std::min({(diameter - o.min_seat_diameter_m) / (2 * h),
                                    (z - o.seat_height_min_m) / h, (o.seat_height_max_m - z) / h});
      if (seat > best.seat_score) {
        best.seat_score = seat;
        best.seat_diameter = diameter;
        best.seat_height = z;
      }
    }
    ++regions;
  }
  return best;
}

}  // namespace

absl::Status ValidateEvidenceOptions(const EvidenceOptions& o) {
  auto out_of = [](const char* name, double value, const char* range) {
    return absl::InvalidArgumentError(
        absl::StrCat("fill option ", name, " is ", value, "; it must be ", range));
  };
  if (o.voxels_along_longest < 8 || o.voxels_along_longest > 256)
    return out_of("voxels_along_longest", o.voxels_along_longest, "8 to 256");
  const std::pair<const char*, double> lengths[] = {
      {"small_object_diameter_m", o.small_object_diameter_m},
      {"min_liquid_depth_m", o.min_liquid_depth_m},
      {"min_stack_diameter_m", o.min_stack_diameter_m},
      {"min_seat_diameter_m", o.min_seat_diameter_m}};
  for (const auto& [name, value] : lengths) {
    if (!(value > 0 && value <= 10)) return out_of(name, value, "above 0 and at most 10 m");
  }
  if (!(o.level_tolerance_deg > 0 && o.level_tolerance_deg < 45))
    return out_of("level_tolerance_deg", o.level_tolerance_deg, "between 0 and 45 degrees");
  if (!(o.seat_height_min_m >= 0 && o.seat_height_min_m < o.seat_height_max_m &&
        o.seat_height_max_m <= 10))
    return out_of("seat_height_max_m", o.seat_height_max_m,
                  "above seat_height_min_m (>= 0) and at most 10 m");
  if (!(o.rolling_turn_deg >= kTurnStepDeg && o.rolling_turn_deg <= 180))
    return out_of("rolling_turn_deg", o.rolling_turn_deg, "5 to 180 degrees");
  if (!(o.max_rolling_change > 0 && o.max_rolling_change < 1))
    return out_of("max_rolling_change", o.max_rolling_change, "between 0 and 1");
  return absl::OkStatus();
}

std::string EvidenceParamsKey(const EvidenceOptions& o) {
  return absl::StrCat("evidence:v", kAlgorithmVersion, ":vox=", o.voxels_along_longest,
                      ":ball=", o.small_object_diameter_m, ":liq=", o.min_liquid_depth_m,
                      ":level=", o.level_tolerance_deg, ":stack=", o.min_stack_diameter_m,
                      ":seat=", o.min_seat_diameter_m, ",", o.seat_height_min_m, ",",
                      o.seat_height_max_m, ":roll=", o.rolling_turn_deg, ",", o.max_rolling_change);
}

PoseEvidence ComputePoseEvidence(const TriangleMesh& mesh,
                                 const std::vector<Eigen::Vector3d>& hull_vertices,
                                 const Eigen::Vector3d& center_of_mass,
                                 const Eigen::Matrix4d& table_from_model,
                                 const EvidenceOptions& o) {
  const Eigen::Matrix3d rotation = table_from_model.topLeftCorner<3, 3>();
  const Eigen::Vector3d translation = table_from_model.topRightCorner<3, 1>();
  std::vector<Eigen::Vector3d> vertices;
  vertices.reserve(mesh.vertices.size());
  for (const Eigen::Vector3d& v : mesh.vertices) vertices.push_back(rotation * v + translation);
  std::vector<Eigen::Vector3d> hull;
  for (const Eigen::Vector3d& v : hull_vertices) hull.push_back(rotation * v + translation);
  const Eigen::Vector3d centre = rotation * center_of_mass + translation;

  PoseEvidence e;
  const BoundingBox box = ComputeBoundingBox(vertices);
  const double longest = box.Extent().maxCoeff();
  if (longest <= 0) return e;
  const double h = longest / o.voxels_along_longest;
  e.voxel_m = h;
  VoxelGrid grid(vertices, h);
  grid.AddMesh(vertices, mesh.faces);

  const PourResult water = Pour(grid, grid.wall(), 1);
  e.liquid_volume_m3 = water.held_voxels * h * h * h;
  e.liquid_depth_m = water.max_depth_voxels * h;
  e.liquid_opening_m2 = water.open_surface_voxels * h * h;

  const double ball_radius = o.small_object_diameter_m / 2;
  const PourResult balls = Pour(grid, grid.GrownWall(ball_radius), 1);
  e.contained_volume_m3 = balls.held_voxels * h * h * h;
  e.contained_depth_m = balls.max_depth_voxels * h;
  // Columns where a ball is held (at least its radius deep), widened by its radius: a load put
  // there falls into the cavity.
  const int nx = grid.nx(), ny = grid.ny();
  std::vector<uint8_t> cavity(static_cast<size_t>(nx * ny), 0);
  const int deep = std::max(1, static_cast<int>(std::ceil(ball_radius / h - 1e-9)));
  for (int z = 0; z < grid.nz(); ++z) {
    for (int i = 0; i < nx * ny; ++i) {
      const int level = balls.spill_level[z * nx * ny + i];
      if (level >= 0 && level - z >= deep) cavity[i] = 1;
    }
  }
  const int widen = static_cast<int>(std::ceil(ball_radius / h));
  if (widen > 0) {
    cv::Mat mask(ny, nx, CV_8U, cavity.data());
    cv::dilate(mask, mask,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * widen + 1, 2 * widen + 1}));
  }

  // Support polygon: hull vertices on the table.
  std::vector<Eigen::Vector2d> contact;
  const double on_table = std::max(1e-4, 0.005 * box.Diagonal());
  for (const Eigen::Vector3d& v : hull) {
    if (v.z() <= on_table) contact.push_back(v.head<2>());
  }
  const std::vector<Eigen::Vector2d> support = ConvexHull2d(contact);
  Eigen::Vector2d long_axis(1, 0);
  if (contact.size() >= 2) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : contact) mean += p;
    mean /= static_cast<double>(contact.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto& p : contact) cov += (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(cov);
    long_axis = solver.eigenvectors().col(1);
  }

  e.rolling_height_change = RollingHeightChange(hull, centre, o.rolling_turn_deg * kDeg, long_axis);

  const TopSurface top =
      RasteriseTop(vertices, mesh.faces, grid, std::cos(o.level_tolerance_deg * kDeg));
  const LoadDiscs discs = FindLoadDiscs(top, cavity, grid, support, o);
  e.flat_top_diameter_m = discs.stack_diameter;
  e.flat_top_height_m = discs.stack_height;
  e.seat_diameter_m = discs.seat_diameter;
  e.seat_height_m = discs.seat_height;

  // A vessel: fillable from above, at least the small object's size deep, and deep for its
  // own height (a seat's dip or a shelf's lip holds a little water but is no container).
  const double vessel_depth = kVesselDepthShare * box.max.z();
  auto& p = e.available_probability;
  p[static_cast<int>(Affordance::kContainment)] =
      balls.open_surface_voxels == 0
          ? 0
          : Logistic((e.contained_depth_m - std::max(ball_radius, vessel_depth)) / h);
  p[static_cast<int>(Affordance::kLiquidContainment)] =
      water.open_surface_voxels * h * h < M_PI / 4 * kPourStreamDiameterM * kPourStreamDiameterM
          ? 0
          : Logistic((e.liquid_depth_m - std::max(o.min_liquid_depth_m, vessel_depth)) / h);
  p[static_cast<int>(Affordance::kRollable)] =
      Logistic((o.max_rolling_change - e.rolling_height_change) / (o.max_rolling_change / 4));
  p[static_cast<int>(Affordance::kStackableOnto)] = Logistic(discs.stack_score);
  p[static_cast<int>(Affordance::kSittable)] = Logistic(discs.seat_score);
  // Unstable: the tipping angle, to a degree.
  const double margin = SignedDistanceInside(support, centre.head<2>());
  const double tipping_deg =
      support.size() < 3 ? 0 : std::atan2(std::max(0.0, margin), centre.z()) / kDeg;
  p[static_cast<int>(Affordance::kUnstable)] =
      Logistic((kUnstableTippingAngleDeg - tipping_deg) / 1.0);
  return e;
}

ModelPoses ModelPosesOf(const std::vector<StablePose>& poses) {
  ModelPoses out;
  for (const StablePose& pose : poses) {
    out.ups.push_back(pose.up);
    out.table_from_model.push_back(pose.table_from_model.matrix());
    out.probabilities.push_back(pose.probability);
  }
  return out;
}

absl::StatusOr<std::vector<PoseEvidence>> ComputeModelEvidence(
    const TriangleMesh& mesh, const Eigen::Vector3d& center_of_mass, const ModelPoses& poses,
    const EvidenceOptions& options, int max_measured_poses) {
  RETURN_IF_ERROR(ValidateEvidenceOptions(options));
  ASSIGN_OR_RETURN(const ConvexHull hull, ComputeConvexHull(mesh.vertices));
  // The rolling test turns every hull vertex: a fine sphere's 80k would cost seconds, and 4096
  // of them spaced evenly through qhull's order keep its facets within a few degrees.
  std::vector<Eigen::Vector3d> hull_vertices;
  const size_t stride = (hull.mesh.vertices.size() + kMaxRollingVertices - 1) / kMaxRollingVertices;
  for (size_t i = 0; i < hull.mesh.vertices.size(); i += std::max<size_t>(1, stride)) {
    hull_vertices.push_back(hull.mesh.vertices[i]);
  }
  const size_t n = poses.ups.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return poses.probabilities[a] > poses.probabilities[b];
  });
  std::vector<PoseEvidence> out(n);
  std::vector<size_t> measured;
  double covered = 0;
  for (size_t i : order) {
    if (!measured.empty() &&
        (covered >= 0.99 || static_cast<int>(measured.size()) >= max_measured_poses))
      break;
    out[i] = ComputePoseEvidence(mesh, hull_vertices, center_of_mass, poses.table_from_model[i],
                                 options);
    measured.push_back(i);
    covered += poses.probabilities[i];
  }
  for (size_t i = 0; i < n; ++i) {
    if (std::find(measured.begin(), measured.end(), i) != measured.end()) continue;
    size_t nearest = measured.front();
    for (size_t m : measured) {
      if (poses.ups[m].dot(poses.ups[i]) > poses.ups[nearest].dot(poses.ups[i])) nearest = m;
    }
    out[i] = out[nearest];
  }
  return out;
}

namespace {
constexpr int kPackedMeasures = 11;
}  // namespace

std::vector<double> PackPoseEvidence(const PoseEvidence& e) {
  std::vector<double> v = {e.liquid_volume_m3,
                           e.liquid_depth_m,
                           e.liquid_opening_m2,
                           e.contained_volume_m3,
                           e.contained_depth_m,
                           e.rolling_height_change,
                           e.flat_top_diameter_m,
                           e.flat_top_height_m,
                           e.seat_diameter_m,
                           e.seat_height_m,
                           e.voxel_m};
  v.insert(v.end(), e.available_probability.begin(), e.available_probability.end());
  return v;
}

std::optional<PoseEvidence> UnpackPoseEvidence(const std::vector<double>& v) {
  if (v.size() != kPackedMeasures + kAffordanceCount) return std::nullopt;
  PoseEvidence e;
  double* fields[kPackedMeasures] = {&e.liquid_volume_m3,
                                     &e.liquid_depth_m,
                                     &e.liquid_opening_m2,
                                     &e.contained_volume_m3,
                                     &e.contained_depth_m,
                                     &e.rolling_height_change,
                                     &e.flat_top_diameter_m,
                                     &e.flat_top_height_m,
                                     &e.seat_diameter_m,
                                     &e.seat_height_m,
                                     &e.voxel_m};
  for (int i = 0; i < kPackedMeasures; ++i) *fields[i] = v[i];
  for (int a = 0; a < kAffordanceCount; ++a) e.available_probability[a] = v[kPackedMeasures + a];
  return e;
}

Posture PostureOf(const Eigen::Vector3d& up_in_model, const Eigen::Vector3d& canonical_up,
                  double com_height_m) {
  Posture p;
  const double norms = up_in_model.norm() * canonical_up.norm();
  p.up_cosine = norms > 0 ? std::clamp(up_in_model.dot(canonical_up) / norms, -1.0, 1.0) : 1.0;
  p.com_height_m = com_height_m;
  return p;
}

std::vector<float> EvidenceFeatures(const PoseEvidence& e, const EvidenceOptions& o,
                                    const Posture& posture) {
  std::vector<float> f;
  f.reserve(kEvidenceFeatureCount);
  for (double p : e.available_probability) f.push_back(static_cast<float>(p));
  f.push_back(static_cast<float>(std::min(5.0, e.liquid_depth_m / o.min_liquid_depth_m)));
  f.push_back(static_cast<float>(std::min(5.0, e.contained_depth_m / o.small_object_diameter_m)));
  f.push_back(static_cast<float>(std::min(1.0, e.rolling_height_change)));
  f.push_back(static_cast<float>(std::min(5.0, e.flat_top_diameter_m / o.min_stack_diameter_m)));
  f.push_back(static_cast<float>(std::min(5.0, e.seat_diameter_m / o.min_seat_diameter_m)));
  f.push_back(static_cast<float>(std::min(5.0, e.seat_height_m / o.seat_height_max_m)));
  const double opening = e.liquid_opening_m2 > 0 ? std::sqrt(e.liquid_opening_m2) : 0;
  f.push_back(static_cast<float>(std::min(5.0, opening / o.min_stack_diameter_m)));
  f.push_back(
      static_cast<float>(std::min(5.0, std::cbrt(e.liquid_volume_m3) / o.min_liquid_depth_m)));
  f.push_back(static_cast<float>(posture.up_cosine));
  // Scale spans orders of magnitude (a 3 cm cup's centre to a 40 cm sofa's): its logarithm,
  // 0 at 10 cm.
  constexpr double kScaleM = 0.1;
  f.push_back(static_cast<float>(std::log(std::max(posture.com_height_m, 1e-3) / kScaleM)));
  return f;
}

}  // namespace afford
