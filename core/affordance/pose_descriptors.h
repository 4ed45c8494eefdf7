#pragma once
// The five pose-dependent global descriptors of paper 000 (section III-C), computed with the
// mesh resting on a stable plane. In the table frame of a stable pose the support plane is
// z = 0, N_p = +Z, and C_p (the centre of mass projected on the plane) is the origin.
//
// Yaw about N_p is arbitrary in a stable pose. SEE and SHOT depend on it, so they are computed
// in a yaw fixed by the shape: x along the major axis of the surface's projection on the
// plane (area-weighted), signed so the third moment along x is positive. NDS, spin image and
// the PFH variant do not depend on yaw.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/affordance/computed_evidence.h"
#include "core/geometry/mesh.h"

namespace afford {

// The paper's five (NDS in two sizes), and beyond the paper kGeometry: twelve numbers about
// how the model rests (tipping angle, stability margin, contact patch, heights, upward-facing
// area; see pose_descriptors.cc), which the histograms, normalised to the model's size,
// cannot carry; and kEvidence: the computed evidence's measures and probabilities
// (computed_evidence.h), so the classifiers learn from what each affordance means physically.
enum class PoseDescriptor { kSee = 0, kNds3, kNds5, kShot, kSpin, kPfh, kGeometry, kEvidence };
inline constexpr int kPoseDescriptorCount = 8;
inline constexpr std::array<PoseDescriptor, kPoseDescriptorCount> kAllPoseDescriptors = {
    PoseDescriptor::kSee,      PoseDescriptor::kNds3,    PoseDescriptor::kNds5,
    PoseDescriptor::kShot,     PoseDescriptor::kSpin,    PoseDescriptor::kPfh,
    PoseDescriptor::kGeometry, PoseDescriptor::kEvidence};

// "see", "nds3", "nds5", "shot", "spin", "pfh", "geom", "evidence".
std::string PoseDescriptorName(PoseDescriptor descriptor);
absl::StatusOr<PoseDescriptor> ParsePoseDescriptor(std::string_view name);

struct PoseDescriptorOptions {
  int sample_count = 20000;  // surface points for NDS, SHOT, spin image and PFH
  uint64_t seed = 1;
  int see_subdivisions = 2;   // icosahedron subdivisions: 20 * 4^k directions (320)
  int nds_bins = 45;          // per slice, over dot(N_p, n) in [-1, 1]
  int shot_cosine_bins = 11;  // per volume; 8 azimuth x 2 elevation x 2 radial volumes
  int spin_radial_bins = 32;
  int spin_height_bins = 64;
  double spin_sweep_deg = 10;  // the plane's angular step; see pose_descriptors.cc
  int pfh_bins = 45;           // per histogram, five histograms
  EvidenceOptions evidence;
  // The model's declared up (its up axis, model frame), which the evidence descriptor's posture
  // is measured against (computed_evidence.h): per model, not per service.
  Eigen::Vector3d canonical_up = Eigen::Vector3d::UnitZ();
};

// Number of values of a descriptor under `options`.
int PoseDescriptorSize(PoseDescriptor descriptor, const PoseDescriptorOptions& options);

// Identifies the algorithm version and every parameter that changes the values: part of the
// cache key, so a change of either never serves a stale descriptor.
std::string PoseDescriptorParamsKey(PoseDescriptor descriptor,
                                    const PoseDescriptorOptions& options);

// Computes the requested descriptors of `mesh` (model frame, metres) resting in the pose
// `table_from_model` (support plane z = 0, up +Z, origin under the centre of mass);
// `center_of_mass` is in the model frame (kGeometry needs its height).
// The result has one vector per requested descriptor, in request order. INVALID_ARGUMENT for
// a mesh without area.
absl::StatusOr<std::vector<std::vector<float>>> ComputePoseDescriptors(
    const TriangleMesh& mesh, const Eigen::Vector3d& center_of_mass,
    const Eigen::Matrix4d& table_from_model, const std::vector<PoseDescriptor>& descriptors,
    const PoseDescriptorOptions& options);

// The unit directions of the SEE rays (face centres of the subdivided icosahedron), in the
// canonical-yaw table frame, in bin order.
std::vector<Eigen::Vector3d> SphericalExtentDirections(int subdivisions);

}  // namespace afford
