#include "bench/shared_meshes.h"

#include <cstdio>
#include <fstream>

#include "client/mesh_manifest.h"
#include "core/geometry/surface_sampling.h"
#include "core/stable_poses/model_analysis.h"

namespace afford::bench {

namespace fs = std::filesystem;
namespace pb = ::affordance::v1;

std::vector<SharedMesh> LoadSharedMeshes(
    const fs::path& data, const std::vector<std::string>& sources,
    const std::function<bool(const std::string&, const BoundingBox&)>& keep) {
  std::vector<SharedMesh> out;
  for (const std::string& source : sources) {
    std::vector<client::ManifestEntry> entries;
    std::string error;
    if (!client::ReadMeshManifest(data / "meshes" / source / "manifest.csv", entries, error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      continue;
    }
    for (const client::ManifestEntry& entry : entries) {
      SharedMesh m;
      m.name = entry.name;
      m.category = entry.category;
      m.source = source;
      m.file = entry.file;
      m.scale_to_m = entry.scale_to_m == 0 ? 1 : entry.scale_to_m;
      if (!entry.up_axis.empty()) {
        const auto up = ParseUpAxis(entry.up_axis);
        if (up.ok()) m.up_axis = *up;
      }
      std::ifstream in(m.file, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), {});
      ModelAnalysisOptions options;
      options.import.format = m.file.extension().string().substr(1);
      options.import.scale_to_m = m.scale_to_m;
      auto analysis = AnalyzeModel(bytes, options);
      if (!analysis.ok()) {
        std::fprintf(stderr, "%s: %s\n", m.file.string().c_str(),
                     std::string(analysis.status().message()).c_str());
        continue;
      }
      m.box = analysis->bounding_box;
      if (keep && !keep(m.category, m.box)) continue;
      m.mesh = std::move(analysis->imported.mesh);
      m.poses = std::move(analysis->stable);
      m.samples = SampleSurface(m.mesh, 300, 7).points;
      m.diameter_m = (m.box.max - m.box.min).norm();
      out.push_back(std::move(m));
    }
  }
  return out;
}

pb::RecognizeRequest DepthFrameRequest(const std::string& png, const CameraModel& camera) {
  pb::RecognizeRequest request;
  pb::DepthFrame* frame = request.mutable_frame();
  frame->set_width_px(camera.width_px);
  frame->set_height_px(camera.height_px);
  frame->set_encoding(pb::DEPTH_PNG16);
  frame->set_depth_units_per_m(1000);
  frame->set_data(png);
  frame->mutable_intrinsics()->set_fx_px(camera.fx_px);
  frame->mutable_intrinsics()->set_fy_px(camera.fy_px);
  frame->mutable_intrinsics()->set_cx_px(camera.cx_px);
  frame->mutable_intrinsics()->set_cy_px(camera.cy_px);
  return request;
}

Eigen::Isometry3d FromProto(const pb::Transform& t) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 16; ++r) m(r / 4, r % 4) = t.m(r);
  return Eigen::Isometry3d(m);
}

}  // namespace afford::bench
