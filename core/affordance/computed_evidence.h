#pragma once
// Beyond the papers: what each affordance means physically, measured on the mesh resting in
// one stable pose, with a probability. This is the third source of an affordance's state,
// beside the operator's labels and the classifiers (which also read these measures).
//
//   containment         a small ball (small_object_diameter_m) poured in from above stays: its
//                       centre must climb at least its radius to get out, so at least half of
//                       it sits below the rim (fill.h, walls grown by the ball's radius, so
//                       holes narrower than the ball hold it);
//   liquid-containment  poured water stays in a basin at least min_liquid_depth_m deep: any
//                       hole lets it out;
//                       both need the cavity to open upwards (its free surface seen from
//                       straight above, for water at least a 1 cm pour stream's cross-section:
//                       a jar on its side holds water but cannot be filled)
//                       and to reach down a quarter of the model's height (a vessel is mostly
//                       cavity; the dip of a seat or the lip of a shelf is not one);
//   rollable            turning the model a quarter turn either way about some axis through
//                       its centre of mass, near-horizontal (a lying cone rolls about its own
//                       tilted axis), moves the centre of mass up or down by at most
//                       max_rolling_change of its height: the surface is round about that
//                       axis (tipping over an edge drops the centre: that is no roll);
//   stackable-onto      a level (within level_tolerance_deg: below the friction angle of
//                       ordinary materials) top region, outside any cavity of the model,
//                       holds a disc of min_stack_diameter_m whose centre lies over the
//                       support polygon, so a load there cannot tip the model;
//   sittable            the same for a disc of min_seat_diameter_m at a height between
//                       seat_height_min_m and seat_height_max_m (a child's chair to a high
//                       seat);
//   unstable            the tipping angle below 15 degrees (affordances.h).
//
// Each probability is a logistic of the measure's margin over its threshold, in units of the
// measure's resolution (a voxel, or a share of the rise), so a measure near its threshold is
// close to 0.5: "do not know".
//
// Open and non-watertight meshes need no care for the fill as long as gaps are narrower than
// a voxel; a closed mesh holds nothing (a capped bottle holds no poured water), which is what
// its surface says even where the real object has a removable cap.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/affordance/affordances.h"
#include "core/geometry/mesh.h"
#include "core/stable_poses/stable_poses.h"

namespace afford {

struct EvidenceOptions {
  int voxels_along_longest = 64;          // fill and top-surface resolution
  double small_object_diameter_m = 0.02;  // the ball that must not get out
  double min_liquid_depth_m = 0.02;
  double level_tolerance_deg = 10;
  double min_stack_diameter_m = 0.05;
  double min_seat_diameter_m = 0.25;
  double seat_height_min_m = 0.30;
  double seat_height_max_m = 0.65;
  double rolling_turn_deg = 90;
  double max_rolling_change = 0.05;  // share of the centre of mass height
};

// INVALID_ARGUMENT naming the first option out of its range.
absl::Status ValidateEvidenceOptions(const EvidenceOptions& options);
// Identifies the algorithm version and every option: part of cache keys.
std::string EvidenceParamsKey(const EvidenceOptions& options);

struct PoseEvidence {
  double liquid_volume_m3 = 0;
  double liquid_depth_m = 0;         // deepest point of the held water below its spill level
  double liquid_opening_m2 = 0;      // area of the held water's free surface
  double contained_volume_m3 = 0;    // where the small ball's centre is held
  double contained_depth_m = 0;      // the most the ball's centre must climb to get out
  double rolling_height_change = 1;  // least change over the turn, share of the centre's height
  double flat_top_diameter_m = 0;    // widest load disc on a level top over the support
  double flat_top_height_m = 0;
  double seat_diameter_m = 0;  // the best seat: disc and height (sittable's candidate)
  double seat_height_m = 0;
  double voxel_m = 0;
  std::array<double, kAffordanceCount> available_probability{};  // core order
};

// `hull_vertices`: the convex hull's vertices of `mesh` (model frame); `center_of_mass` in
// the model frame; `table_from_model` puts the model on its stable pose (support z = 0).
PoseEvidence ComputePoseEvidence(const TriangleMesh& mesh,
                                 const std::vector<Eigen::Vector3d>& hull_vertices,
                                 const Eigen::Vector3d& center_of_mass,
                                 const Eigen::Matrix4d& table_from_model,
                                 const EvidenceOptions& options);

// Evidence in every stable pose of a model, given each pose's up (model frame), its
// table_from_model and its probability. The most probable poses are measured until they cover
// 99% of the probability, at most `max_measured_poses`; every other pose takes the evidence of
// the measured pose whose up is nearest (a ball's hundreds of poses, a can's dozens of rolling
// facets, are the same up to symmetry). INVALID_ARGUMENT for bad options or a mesh without a
// hull.
struct ModelPoses {
  std::vector<Eigen::Vector3d> ups;
  std::vector<Eigen::Matrix4d> table_from_model;
  std::vector<double> probabilities;
};
// The ups, placements and probabilities of `poses`, in order.
ModelPoses ModelPosesOf(const std::vector<StablePose>& poses);

absl::StatusOr<std::vector<PoseEvidence>> ComputeModelEvidence(
    const TriangleMesh& mesh, const Eigen::Vector3d& center_of_mass, const ModelPoses& poses,
    const EvidenceOptions& options, int max_measured_poses = 16);

// The evidence as stored (doubles: the measures, then the probabilities) and back; nullopt
// for a stored vector of another length (written by another version).
std::vector<double> PackPoseEvidence(const PoseEvidence& evidence);
std::optional<PoseEvidence> UnpackPoseEvidence(const std::vector<double>& packed);

// How a stable pose stands against the model's design, beside what its surface does: stacking
// onto and sitting on are uses, offered by a chair upright and not by the same chair knocked
// onto its side, though a level panel may carry a load in both, and they are uses at a scale
// (a seat is furniture-sized, a cup is stacked onto upside down).
struct Posture {
  // The pose's up against the model's canonical up: 1 upright, 0 on its side, -1 upside down.
  double up_cosine = 1;
  double com_height_m = 0;  // the centre of mass above the support
};
// `up_in_model`: the pose's up in the model frame; `canonical_up`: the model's declared up.
Posture PostureOf(const Eigen::Vector3d& up_in_model, const Eigen::Vector3d& canonical_up,
                  double com_height_m);

// The measures as classifier features, scale-free where the measure has a natural unit, then
// the posture (its last kPostureFeatureCount values), which only the affordances of use read:
// rolling and tipping over are physics alone.
inline constexpr int kPostureFeatureCount = 2;
inline constexpr int kEvidenceFeatureCount = 14 + kPostureFeatureCount;
inline bool ReadsPosture(Affordance a) {
  return a != Affordance::kRollable && a != Affordance::kUnstable;
}
std::vector<float> EvidenceFeatures(const PoseEvidence& evidence, const EvidenceOptions& options,
                                    const Posture& posture);

}  // namespace afford
