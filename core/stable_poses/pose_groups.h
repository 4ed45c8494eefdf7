#pragma once
// Stable poses seen as a robot sees them: poses whose ups lie close together as one group, and
// the stable pose an object rests in given the support's normal.

#include <Eigen/Geometry>
#include <optional>
#include <vector>

namespace afford {

// Stable poses whose ups lie within 20 degrees of each other (linked through others), as one:
// a can's side is 40 poses of 2% each, and a search over single poses never tried a lying can.
struct StablePoseGroup {
  size_t likeliest = 0;  // the member pose with the highest probability
  double share = 0;      // the members' probabilities summed
};

// The groups of the poses given, largest share first. Quadratic in the poses (a ball has 1280):
// made once per model by a catalogue, not per frame.
std::vector<StablePoseGroup> GroupStablePoses(const std::vector<Eigen::Vector3d>& ups,
                                              const std::vector<double>& probabilities);

// The stable pose the object at `camera_from_object` rests in: the one whose up vector (model
// frame) is closest to the support's normal seen from the object, if within `max_angle_deg`.
std::optional<int> MatchStablePose(const Eigen::Isometry3d& camera_from_object,
                                   const Eigen::Vector3f& table_normal_in_camera,
                                   const std::vector<Eigen::Vector3d>& stable_ups_in_model,
                                   double max_angle_deg = 15.0);

}  // namespace afford
