#pragma once
// Reading the robot CLI's `--json` answers in tests.

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace afford::testing {

// An answered object's `camera_from_object` (a 4 x 4 array of rows) as an isometry.
inline Eigen::Isometry3d CameraFromObject(const nlohmann::json& object) {
  Eigen::Matrix4d m;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) m(i, j) = object["camera_from_object"][i][j];
  return Eigen::Isometry3d(m);
}

}  // namespace afford::testing
