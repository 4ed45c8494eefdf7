#pragma once
// What the benchmarks share: the meshes of ../shared/data/meshes analysed exactly as the server
// analyses them (so that a pose in their frame is a pose in the server's), and the request and
// transform conversions of a synthetic frame.

#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "affordance/v1/affordance.pb.h"
#include "core/geometry/camera.h"
#include "core/geometry/mesh.h"
#include "core/stable_poses/stable_poses.h"

namespace afford::bench {

struct SharedMesh {
  std::string name, category, source;  // source: the manifest's folder (ycb, furniture)
  std::filesystem::path file;
  double scale_to_m = 1;
  Eigen::Vector3d up_axis = Eigen::Vector3d::UnitZ();  // the manifest's, in the model frame
  TriangleMesh mesh;                                   // metres, the server's model frame
  StablePoseResult poses;
  BoundingBox box;
  std::vector<Eigen::Vector3d> samples;  // of its surface, for ADD-S
  double diameter_m = 0;
};

// The meshes of `sources` (folders of DATA/meshes with a manifest.csv) for which `keep`
// (category, bounding box) holds. Meshes that do not import are reported on stderr and left out.
std::vector<SharedMesh> LoadSharedMeshes(
    const std::filesystem::path& data, const std::vector<std::string>& sources,
    const std::function<bool(const std::string& category, const BoundingBox& box)>& keep);

// A 16-bit PNG depth frame in millimetres, as a sensor driver writes it.
::affordance::v1::RecognizeRequest DepthFrameRequest(const std::string& png,
                                                     const CameraModel& camera);

Eigen::Isometry3d FromProto(const ::affordance::v1::Transform& t);

}  // namespace afford::bench
