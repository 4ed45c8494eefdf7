#include "core/affordance/pose_descriptors.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/geometry/convex_hull.h"
#include "core/geometry/primitives.h"
#include "core/geometry/surface_sampling.h"

namespace afford {
namespace {

constexpr std::array<const char*, kPoseDescriptorCount> kNames = {
    "see", "nds3", "nds5", "shot", "spin", "pfh", "geom", "evidence"};
constexpr int kGeometrySize = 16;
// Bump when an algorithm changes its values: cached descriptors of the old version are then
// never read again.
constexpr int kAlgorithmVersion = 1;

constexpr int kShotAzimuthBins = 8;
constexpr int kShotElevationBins = 2;
constexpr int kShotRadialBins = 2;

int Bin(double value, double lo, double hi, int bins) {
  const int b = static_cast<int>(std::floor((value - lo) / (hi - lo) * bins));
  return std::clamp(b, 0, bins - 1);
}

// The model resting in its pose, yaw fixed by the shape (see the header).
struct RestingModel {
  TriangleMesh mesh;  // canonical table frame
  SurfaceSamples samples;
  double com_height_m = 0;
  double height_m = 0;         // highest vertex above the plane
  double planar_radius_m = 0;  // farthest vertex from the N_p axis
};

// Exact surface integrals over the mesh (no sampling noise): the second moments of (x, y)
// give the major axis; the third moment along it, its sign. For a triangle with area A and
// a linear function l taking l_a, l_b, l_c at its corners, the integral of l^2 is
// A/6 (l_a^2 + l_b^2 + l_c^2 + l_a l_b + l_b l_c + l_c l_a) and of l^3 is A/10 times the sum
// of all ten cubic monomials in l_a, l_b, l_c.
Eigen::Matrix3d CanonicalYaw(const TriangleMesh& mesh) {
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int f = 0; f < static_cast<int>(mesh.faces.size()); ++f) {
    const double area = mesh.FaceArea(f);
    const Eigen::Vector2d a = mesh.vertices[mesh.faces[f][0]].head<2>();
    const Eigen::Vector2d b = mesh.vertices[mesh.faces[f][1]].head<2>();
    const Eigen::Vector2d c = mesh.vertices[mesh.faces[f][2]].head<2>();
    const Eigen::Vector2d sum = a + b + c;
    cov += area / 12 *
           (sum * sum.transpose() + a * a.transpose() + b * b.transpose() + c * c.transpose());
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(cov);
  Eigen::Vector2d major = solver.eigenvectors().col(1);  // largest eigenvalue last
  double third_moment = 0;
  for (int f = 0; f < static_cast<int>(mesh.faces.size()); ++f) {
    const double la = mesh.vertices[mesh.faces[f][0]].head<2>().dot(major);
    const double lb = mesh.vertices[mesh.faces[f][1]].head<2>().dot(major);
    const double lc = mesh.vertices[mesh.faces[f][2]].head<2>().dot(major);
    const double cubic = la * la * la + lb * lb * lb + lc * lc * lc + la * la * lb + la * la * lc +
                         lb * lb * la + lb * lb * lc + lc * lc * la + lc * lc * lb + la * lb * lc;
    third_moment += mesh.FaceArea(f) / 10 * cubic;
  }
  if (third_moment < 0) major = -major;
  Eigen::Matrix3d yaw;
  yaw << major.x(), major.y(), 0, -major.y(), major.x(), 0, 0, 0, 1;
  return yaw;  // rows: new x, new y (= z cross x), z
}

RestingModel Rest(const TriangleMesh& mesh, const Eigen::Vector3d& center_of_mass,
                  const Eigen::Matrix4d& table_from_model, const PoseDescriptorOptions& options) {
  RestingModel rest;
  rest.mesh = mesh;
  const Eigen::Matrix3d r = table_from_model.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = table_from_model.topRightCorner<3, 1>();
  for (Eigen::Vector3d& v : rest.mesh.vertices) v = r * v + t;
  rest.com_height_m = (r * center_of_mass + t).z();
  rest.samples = SampleSurface(rest.mesh, options.sample_count, options.seed);
  const Eigen::Matrix3d yaw = CanonicalYaw(rest.mesh);
  for (Eigen::Vector3d& v : rest.mesh.vertices) {
    v = yaw * v;
    rest.height_m = std::max(rest.height_m, v.z());
    rest.planar_radius_m = std::max(rest.planar_radius_m, v.head<2>().norm());
  }
  for (Eigen::Vector3d& p : rest.samples.points) p = yaw * p;
  for (Eigen::Vector3d& n : rest.samples.normals) n = yaw * n;
  return rest;
}

// SEE: the distance from C_p to the last intersection with the mesh along each ray; 0 where
// a ray meets nothing (every ray into the table).
std::vector<float> SphericalExtent(const RestingModel& rest, int subdivisions) {
  const std::vector<Eigen::Vector3d> dirs = SphericalExtentDirections(subdivisions);
  std::vector<double> last(dirs.size(), 0.0);
  for (const Eigen::Vector3i& f : rest.mesh.faces) {
    const Eigen::Vector3d& a = rest.mesh.vertices[f[0]];
    const Eigen::Vector3d& b = rest.mesh.vertices[f[1]];
    const Eigen::Vector3d& c = rest.mesh.vertices[f[2]];
    const Eigen::Vector3d e1 = b - a, e2 = c - a;
    const Eigen::Vector3d centroid = (a + b + c) / 3;
    // Cull by the cone around the centroid direction that holds the corners; no culling for
    // triangles touching the origin or wider than a hemisphere.
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    double cone_cos = -2;
    constexpr double kNear = 1e-9;
    if (a.norm() > kNear && b.norm() > kNear && c.norm() > kNear && centroid.norm() > kNear) {
      axis = centroid.normalized();
      const double corner_cos =
          std::min({axis.dot(a.normalized()), axis.dot(b.normalized()), axis.dot(c.normalized())});
      if (corner_cos > 0) cone_cos = corner_cos - 1e-9;
    }
    const Eigen::Vector3d s = -a;  // ray origin (0) minus the first corner
    const Eigen::Vector3d q = s.cross(e1);
    for (size_t k = 0; k < dirs.size(); ++k) {
      if (dirs[k].dot(axis) < cone_cos) continue;
      // Moller-Trumbore.
      const Eigen::Vector3d p = dirs[k].cross(e2);
      const double det = e1.dot(p);
      if (std::abs(det) < 1e-15) continue;
      const double u = s.dot(p) / det;
      if (u < -1e-12 || u > 1 + 1e-12) continue;
      const double v = dirs[k].dot(q) / det;
      if (v < -1e-12 || u + v > 1 + 1e-12) continue;
      const double dist = e2.dot(q) / det;
      if (dist > 1e-9) last[k] = std::max(last[k], dist);
    }
  }
  return std::vector<float>(last.begin(), last.end());
}

// NDS: per slab along N_p, a histogram of dot(N_p, n); shares of all samples.
std::vector<float> NormalDistributionsSliced(const RestingModel& rest, int slices, int bins) {
  std::vector<float> h(slices * bins, 0.0f);
  const SurfaceSamples& s = rest.samples;
  const float w = 1.0f / static_cast<float>(s.points.size());
  for (size_t i = 0; i < s.points.size(); ++i) {
    const int slab = Bin(s.points[i].z(), 0, rest.height_m, slices);
    h[slab * bins + Bin(s.normals[i].z(), -1, 1, bins)] += w;
  }
  return h;
}

// Global SHOT (Tombari et al. 2010) at C_p with the frame (x canonical, z = N_p): 8 azimuth x
// 2 elevation x 2 radial volumes, a histogram of cos(n, N_p) in each, interpolated linearly in
// cosine, azimuth and radius as SHOT does; unit L2 norm.
std::vector<float> GlobalShot(const RestingModel& rest, int cosine_bins) {
  const int volumes = kShotAzimuthBins * kShotElevationBins * kShotRadialBins;
  std::vector<double> h(volumes * cosine_bins, 0.0);
  double radius = 0;
  for (const Eigen::Vector3d& p : rest.samples.points) radius = std::max(radius, p.norm());
  if (radius <= 0) return std::vector<float>(h.size(), 0.0f);
  auto index = [&](int az, int el, int rad, int cb) {
    return ((az * kShotElevationBins + el) * kShotRadialBins + rad) * cosine_bins + cb;
  };
  for (size_t i = 0; i < rest.samples.points.size(); ++i) {
    const Eigen::Vector3d& p = rest.samples.points[i];
    const int el = p.z() >= 0 ? 1 : 0;
    // Continuous bin coordinates, centred on bins.
    const double cb = (rest.samples.normals[i].z() + 1) / 2 * cosine_bins - 0.5;
    const double az = (std::atan2(p.y(), p.x()) + M_PI) / (2 * M_PI) * kShotAzimuthBins - 0.5;
    const double rd = p.norm() / radius * kShotRadialBins - 0.5;
    const int cb0 = static_cast<int>(std::floor(cb));
    const int az0 = static_cast<int>(std::floor(az));
    const int rd0 = static_cast<int>(std::floor(rd));
    for (int dc = 0; dc < 2; ++dc) {
      const int c = cb0 + dc;
      if (c < 0 || c >= cosine_bins) continue;
      const double wc = dc ? cb - cb0 : 1 - (cb - cb0);
      for (int da = 0; da < 2; ++da) {
        const int a = ((az0 + da) % kShotAzimuthBins + kShotAzimuthBins) % kShotAzimuthBins;
        const double wa = da ? az - az0 : 1 - (az - az0);
        for (int dr = 0; dr < 2; ++dr) {
          const int r = rd0 + dr;
          if (r < 0 || r >= kShotRadialBins) continue;
          const double wr = dr ? rd - rd0 : 1 - (rd - rd0);
          h[index(a, el, r, c)] += wc * wa * wr;
        }
      }
    }
  }
  double norm = 0;
  for (double v : h) norm += v * v;
  norm = std::sqrt(norm);
  std::vector<float> out(h.size());
  for (size_t i = 0; i < h.size(); ++i) out[i] = norm > 0 ? static_cast<float>(h[i] / norm) : 0;
  return out;
}

// Spin image about N_p through C_p: radial distance from the axis (0 .. farthest projected
// vertex) by height (0 .. model height). The paper sweeps the image plane in 10-degree steps
// and accumulates the points it meets; with a plane as thick as the step every point is met
// exactly once, so that is binning every sample (sweep_deg only documents the equivalence).
// Rows are heights, columns radii; shares of all samples.
std::vector<float> SpinImage(const RestingModel& rest, int radial_bins, int height_bins) {
  std::vector<float> h(radial_bins * height_bins, 0.0f);
  const float w = 1.0f / static_cast<float>(rest.samples.points.size());
  for (const Eigen::Vector3d& p : rest.samples.points) {
    const int col = Bin(p.head<2>().norm(), 0, rest.planar_radius_m, radial_bins);
    const int row = Bin(p.z(), 0, rest.height_m, height_bins);
    h[row * radial_bins + col] += w;
  }
  return h;
}

// The PFH variant: every sample (p, n) against (C_p, N_p); histograms of cos(alpha),
// cos(phi), theta, height along N_p and distance in the plane; shares of the samples used.
std::vector<float> PfhVariant(const RestingModel& rest, int bins) {
  std::vector<float> h(5 * bins, 0.0f);
  const Eigen::Vector3d u = Eigen::Vector3d::UnitZ();
  int used = 0;
  for (size_t i = 0; i < rest.samples.points.size(); ++i) {
    const Eigen::Vector3d& d = rest.samples.points[i];
    const double dist = d.norm();
    if (dist < 1e-12) continue;
    const Eigen::Vector3d& n = rest.samples.normals[i];
    Eigen::Vector3d v = (d / dist).cross(u);
    // On the N_p axis v is undefined: any direction perpendicular to u gives the same alpha
    // distribution by symmetry; take x.
    v = v.norm() > 1e-12 ? v.normalized() : Eigen::Vector3d::UnitX();
    const Eigen::Vector3d w = u.cross(v);
    const double cos_alpha = v.dot(n);
    const double cos_phi = u.dot(d) / dist;
    const double theta = std::atan2(w.dot(n), u.dot(n));
    h[0 * bins + Bin(cos_alpha, -1, 1, bins)] += 1;
    h[1 * bins + Bin(cos_phi, -1, 1, bins)] += 1;
    h[2 * bins + Bin(theta, -M_PI, M_PI, bins)] += 1;
    h[3 * bins + Bin(d.z(), 0, rest.height_m, bins)] += 1;
    h[4 * bins + Bin(d.head<2>().norm(), 0, rest.planar_radius_m, bins)] += 1;
    ++used;
  }
  if (used > 0) {
    for (float& x : h) x /= static_cast<float>(used);
  }
  return h;
}

// Beyond the paper: how the model rests. Contact = vertices within 0.5% of the height (and
// 0.1 mm) of the plane; their convex hull is the contact patch.
//  0 tipping angle atan(margin / com height), rad     6 log planar radius (m)
//  1 margin / planar radius                           7 contact patch elongation (minor/major)
//  2 com height / height                              8 area share within 2% of the plane
//  3 contact patch area / (pi R^2)                    9 area share facing up (n_z > 0.95)
//  4 height / planar radius                          10 mean height of up-facing area / height
//  5 log height (m)                                  11 area share facing down above 5% height
// 12-15 rolling: how far the centre of mass rises, relative to its height, when the model is
//  turned about a horizontal axis through it (canonical x, then y) by 15 and 30 degrees and
//  set down again, mean of both senses. About 0 for a round cross-section (a can lying, a
//  ball), large for a box on a face.
std::vector<float> RestingGeometry(const RestingModel& rest) {
  const double h = rest.height_m, r = rest.planar_radius_m;
  const double contact_tol = std::max(1e-4, 0.005 * h);
  std::vector<cv::Point2f> contact;
  for (const Eigen::Vector3d& v : rest.mesh.vertices) {
    if (v.z() <= contact_tol)
      contact.emplace_back(static_cast<float>(v.x()), static_cast<float>(v.y()));
  }
  double margin = 0, patch_area = 0, elongation = 0;
  if (contact.size() >= 3) {
    std::vector<cv::Point2f> hull;
    cv::convexHull(contact, hull);
    patch_area = cv::contourArea(hull);
    margin = std::max(0.0, cv::pointPolygonTest(hull, cv::Point2f(0, 0), true));
  }
  if (contact.size() >= 2) {
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : contact) mean += Eigen::Vector2d(p.x, p.y);
    mean /= static_cast<double>(contact.size());
    for (const auto& p : contact) {
      const Eigen::Vector2d d = Eigen::Vector2d(p.x, p.y) - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(cov);
    const double major = std::max(solver.eigenvalues()(1), 1e-30);
    elongation = std::sqrt(std::max(0.0, solver.eigenvalues()(0)) / major);
  }
  double near_plane = 0, up = 0, up_height = 0, down_above = 0;
  const double n = static_cast<double>(rest.samples.points.size());
  for (size_t i = 0; i < rest.samples.points.size(); ++i) {
    const double z = rest.samples.points[i].z(), nz = rest.samples.normals[i].z();
    if (z <= 0.02 * h) near_plane += 1;
    if (nz > 0.95) {
      up += 1;
      up_height += z;
    }
    if (nz < -0.95 && z > 0.05 * h) down_above += 1;
  }
  const double com_h = std::max(rest.com_height_m, 1e-9);
  const Eigen::Vector3d com(0, 0, rest.com_height_m);
  std::vector<float> rolling;
  const Eigen::Vector3d axes[] = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()};
  for (const Eigen::Vector3d& axis : axes) {
    for (double deg : {15.0, 30.0}) {
      double rise = 0;
      for (double sense : {-1.0, 1.0}) {
        const Eigen::Matrix3d turn =
            Eigen::AngleAxisd(sense * deg * M_PI / 180, axis).toRotationMatrix();
        double lowest = std::numeric_limits<double>::infinity();
        for (const Eigen::Vector3d& v : rest.mesh.vertices) {
          lowest = std::min(lowest, (turn * (v - com)).z() + com.z());
        }
        rise += -lowest / com_h / 2;
      }
      rolling.push_back(static_cast<float>(rise));
    }
  }
  return {static_cast<float>(std::atan2(margin, com_h)),
          static_cast<float>(margin / r),
          static_cast<float>(rest.com_height_m / h),
          static_cast<float>(patch_area / (M_PI * r * r)),
          static_cast<float>(h / r),
          static_cast<float>(std::log(h)),
          static_cast<float>(std::log(r)),
          static_cast<float>(elongation),
          static_cast<float>(near_plane / n),
          static_cast<float>(up / n),
          static_cast<float>(up > 0 ? up_height / up / h : 0),
          static_cast<float>(down_above / n),
          rolling[0],
          rolling[1],
          rolling[2],
          rolling[3]};
}

}  // namespace

std::string PoseDescriptorName(PoseDescriptor descriptor) {
  return kNames[static_cast<int>(descriptor)];
}

absl::StatusOr<PoseDescriptor> ParsePoseDescriptor(std::string_view name) {
  for (int i = 0; i < kPoseDescriptorCount; ++i) {
    if (name == kNames[i]) return static_cast<PoseDescriptor>(i);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown descriptor '", std::string(name),
                   "'; expected see, nds3, nds5, shot, spin, pfh, geom, evidence"));
}

int PoseDescriptorSize(PoseDescriptor descriptor, const PoseDescriptorOptions& o) {
  switch (descriptor) {
    case PoseDescriptor::kSee:
      return 20 * (1 << (2 * o.see_subdivisions));
    case PoseDescriptor::kNds3:
      return 3 * o.nds_bins;
    case PoseDescriptor::kNds5:
      return 5 * o.nds_bins;
    case PoseDescriptor::kShot:
      return kShotAzimuthBins * kShotElevationBins * kShotRadialBins * o.shot_cosine_bins;
    case PoseDescriptor::kSpin:
      return o.spin_radial_bins * o.spin_height_bins;
    case PoseDescriptor::kPfh:
      return 5 * o.pfh_bins;
    case PoseDescriptor::kGeometry:
      return kGeometrySize;
    case PoseDescriptor::kEvidence:
      return kEvidenceFeatureCount;
  }
  return 0;
}

std::string PoseDescriptorParamsKey(PoseDescriptor descriptor, const PoseDescriptorOptions& o) {
  std::string key = absl::StrCat(PoseDescriptorName(descriptor), ":v", kAlgorithmVersion);
  switch (descriptor) {
    case PoseDescriptor::kSee:
      absl::StrAppend(&key, ":sub=", o.see_subdivisions);
      break;
    case PoseDescriptor::kNds3:
    case PoseDescriptor::kNds5:
      absl::StrAppend(&key, ":bins=", o.nds_bins);
      break;
    case PoseDescriptor::kShot:
      absl::StrAppend(&key, ":cos=", o.shot_cosine_bins);
      break;
    case PoseDescriptor::kSpin:
      absl::StrAppend(&key, ":r=", o.spin_radial_bins, ":h=", o.spin_height_bins,
                      ":sweep=", o.spin_sweep_deg);
      break;
    case PoseDescriptor::kPfh:
      absl::StrAppend(&key, ":bins=", o.pfh_bins);
      break;
    case PoseDescriptor::kGeometry:
      absl::StrAppend(&key, ":size=", kGeometrySize);
      break;
    case PoseDescriptor::kEvidence:
      // Reads the mesh itself, not the samples; the posture against the canonical up.
      return absl::StrCat(EvidenceParamsKey(o.evidence), ":posture1:up=", o.canonical_up.x(), ",",
                          o.canonical_up.y(), ",", o.canonical_up.z());
  }
  // Every descriptor sees the samples (SEE through the canonical yaw).
  absl::StrAppend(&key, ":n=", o.sample_count, ":seed=", o.seed);
  return key;
}

std::vector<Eigen::Vector3d> SphericalExtentDirections(int subdivisions) {
  const TriangleMesh sphere = MakeIcosphere(1.0, subdivisions);
  std::vector<Eigen::Vector3d> dirs;
  dirs.reserve(sphere.faces.size());
  for (const Eigen::Vector3i& f : sphere.faces) {
    dirs.push_back(
        (sphere.vertices[f[0]] + sphere.vertices[f[1]] + sphere.vertices[f[2]]).normalized());
  }
  return dirs;
}

absl::StatusOr<std::vector<std::vector<float>>> ComputePoseDescriptors(
    const TriangleMesh& mesh, const Eigen::Vector3d& center_of_mass,
    const Eigen::Matrix4d& table_from_model, const std::vector<PoseDescriptor>& descriptors,
    const PoseDescriptorOptions& options) {
  const RestingModel rest = Rest(mesh, center_of_mass, table_from_model, options);
  if (rest.samples.points.empty() || rest.height_m <= 0 || rest.planar_radius_m <= 0) {
    return absl::InvalidArgumentError("mesh has no surface above its support plane to describe");
  }
  std::vector<std::vector<float>> out;
  out.reserve(descriptors.size());
  for (PoseDescriptor d : descriptors) {
    switch (d) {
      case PoseDescriptor::kSee:
        out.push_back(SphericalExtent(rest, options.see_subdivisions));
        break;
      case PoseDescriptor::kNds3:
        out.push_back(NormalDistributionsSliced(rest, 3, options.nds_bins));
        break;
      case PoseDescriptor::kNds5:
        out.push_back(NormalDistributionsSliced(rest, 5, options.nds_bins));
        break;
      case PoseDescriptor::kShot:
        out.push_back(GlobalShot(rest, options.shot_cosine_bins));
        break;
      case PoseDescriptor::kSpin:
        out.push_back(SpinImage(rest, options.spin_radial_bins, options.spin_height_bins));
        break;
      case PoseDescriptor::kPfh:
        out.push_back(PfhVariant(rest, options.pfh_bins));
        break;
      case PoseDescriptor::kGeometry:
        out.push_back(RestingGeometry(rest));
        break;
      case PoseDescriptor::kEvidence: {
        RETURN_IF_ERROR(ValidateEvidenceOptions(options.evidence));
        ASSIGN_OR_RETURN(const ConvexHull hull, ComputeConvexHull(mesh.vertices));
        const PoseEvidence evidence = ComputePoseEvidence(mesh, hull.mesh.vertices, center_of_mass,
                                                          table_from_model, options.evidence);
        const Eigen::Vector3d up_in_model =
            table_from_model.topLeftCorner<3, 3>().transpose() * Eigen::Vector3d::UnitZ();
        out.push_back(
            EvidenceFeatures(evidence, options.evidence,
                             PostureOf(up_in_model, options.canonical_up, rest.com_height_m)));
        break;
      }
    }
  }
  return out;
}

}  // namespace afford
