#pragma once
// View-based global descriptors (paper 000 §IV-A): a partial view of an object, a rendered model
// view or a scene cluster, described by CVFH, VFH or ESF; each histogram with the centroid and
// normal it is taken from and its camera roll histogram (CRH), from which the last degree of
// freedom of a pose follows. PCL stays inside the .cc.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"

namespace afford {

enum class ViewDescriptor { kCvfh, kVfh, kEsf };
inline constexpr std::array<ViewDescriptor, 3> kAllViewDescriptors = {
    ViewDescriptor::kCvfh, ViewDescriptor::kVfh, ViewDescriptor::kEsf};
// "cvfh" (also ""), "vfh", "esf".
absl::StatusOr<ViewDescriptor> ParseViewDescriptor(const std::string& name);

struct ViewSignature {
  std::vector<float> histogram;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();
  std::array<float, 90> roll_histogram{};
};

// A view's signatures by ViewDescriptor (CVFH gives one per smooth region).
using ViewSignatures = std::array<std::vector<ViewSignature>, 3>;

// Where describing (and rendering) views spent its time, summed over threads.
struct ViewTimings {
  double render_s = 0, downsample_s = 0, normals_s = 0, cvfh_s = 0, vfh_s = 0, esf_s = 0, crh_s = 0;
  void Add(const ViewTimings& other);
};

// The centroid of the points of each voxel of a `voxel_m` grid (PCL's VoxelGrid).
std::vector<Eigen::Vector3f> DownsampleToVoxels(const std::vector<Eigen::Vector3f>& points,
                                                double voxel_m);

// The signatures of `kinds` of one partial view (downsampled points in its camera frame, the
// camera at the origin); the other kinds stay empty, and all do for fewer than 20 points with
// normals. Normals are fitted over `normal_radius_m`; CVFH's smooth regions join neighbours
// within three voxels (at most the normal radius) whose normals differ by under 5 degrees.
ViewSignatures DescribeView(const std::vector<Eigen::Vector3f>& points, double voxel_m,
                            double normal_radius_m, const std::vector<ViewDescriptor>& kinds,
                            ViewTimings* timings = nullptr);

inline constexpr size_t kPooledBins = 8;

// Histograms pooled: sums of consecutive blocks of kPooledBins bins. The L1 distance of two
// pooled histograms is a lower bound of theirs, with which matching skips most of the
// catalogue without computing its distances.
std::vector<float> PoolHistogram(const std::vector<float>& histogram);

// Every signature of one descriptor kind of a model's views, pooled, one row after the other
// in view and signature order: what matching reads for every signature of the catalogue.
struct PooledSignatures {
  size_t bins = 0;    // of every histogram of the kind
  size_t blocks = 0;  // per row: their pooled size
  std::vector<float> rows;
  std::vector<std::pair<uint32_t, uint32_t>> owners;  // per row: (view, signature)
};

}  // namespace afford
