// Why a synthetic object was missed: one shared mesh rendered on a floor (or a table) with a
// sensor's noise, recognised in-process against a few models, and the truth pose verified as
// recognition would verify it — as placed, and after ICP from there. When the truth scores
// well and the answer does not, the search missed it; when the truth scores badly too, the
// verification (or the segmentation) does not see the object as it is.
//
// Usage:
//   recognition_probe --model NAME [--pose K] [--distance M] [--eye M] [--yaw RAD]
//       [--sensor kinect|realsense|clean] [--seed S] [--also NAME,NAME] [--data DIR]
//       [--save FRAME.png]

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>

#include "absl/strings/str_split.h"
#include "bench/shared_meshes.h"
#include "core/geometry/point_sets.h"
#include "core/recognition/frame_context.h"
#include "core/recognition/frame_recognition.h"
#include "core/recognition/model_views.h"
#include "core/recognition/pose_search.h"
#include "core/recognition/segmentation.h"
#include "core/recognition/size_prior.h"
#include "core/stable_poses/stable_poses.h"
#include "sim/synthetic_scene.h"

using afford::bench::SharedMesh;
namespace ri = afford::recognition_internal;

namespace {

const char* RefusalName(afford::Refusal r) {
  switch (r) {
    case afford::Refusal::kNone:
      return "none";
    case afford::Refusal::kContradicted:
      return "contradicted";
    case afford::Refusal::kSinks:
      return "sinks";
    case afford::Refusal::kPartNotResting:
      return "part not resting";
    case afford::Refusal::kExplainsTooLittle:
      return "explains too little";
    case afford::Refusal::kLowScore:
      return "low score";
    case afford::Refusal::kUnsure:
      return "unsure";
    case afford::Refusal::kColourDisagrees:
      return "colour disagrees";
    case afford::Refusal::kSizeDiffers:
      return "size differs";
  }
  return "?";
}

void PrintVerification(const char* what, const ri::Refined& r) {
  std::printf("  %-22s score %.3f  support %.3f  explained %.3f\n", what, r.verification.score,
              r.verification.precision, r.verification.recall);
}

int Run(const std::map<std::string, std::string>& flags) {
  auto flag = [&](const std::string& name, const std::string& fallback) {
    auto it = flags.find(name);
    return it == flags.end() ? fallback : it->second;
  };
  const std::string name = flag("model", "");
  std::vector<std::string> wanted = {name};
  for (const absl::string_view other : absl::StrSplit(flag("also", ""), ',', absl::SkipEmpty()))
    wanted.emplace_back(other);
  std::vector<SharedMesh> meshes = afford::bench::LoadSharedMeshes(
      flag("data", "../shared/data"), {"ycb", "furniture"},
      [](const std::string&, const afford::BoundingBox&) { return true; });
  std::vector<const SharedMesh*> chosen;
  for (const std::string& w : wanted) {
    for (const SharedMesh& m : meshes)
      if (m.name == w) chosen.push_back(&m);
  }
  if (chosen.size() != wanted.size()) {
    std::fprintf(stderr, "recognition_probe: not every model named is a shared mesh\n");
    return 1;
  }
  const SharedMesh& truth = *chosen[0];
  const int pose = std::stoi(flag("pose", "-1")) >= 0 ? std::stoi(flag("pose", "-1")) : [&] {
    int best = 0;
    for (size_t k = 0; k < truth.poses.poses.size(); ++k)
      if (truth.poses.poses[k].up.dot(truth.up_axis) >
          truth.poses.poses[best].up.dot(truth.up_axis))
        best = static_cast<int>(k);
    return best;
  }();

  // Views as the server makes them.
  std::vector<afford::ModelViews> views(chosen.size());
  std::vector<afford::RecognitionModel> models;
  for (size_t i = 0; i < chosen.size(); ++i) {
    auto v = afford::RenderModelViews(chosen[i]->mesh);
    if (!v.ok()) {
      std::fprintf(stderr, "views of %s: %s\n", chosen[i]->name.c_str(),
                   std::string(v.status().message()).c_str());
      return 1;
    }
    views[i] = std::move(*v);
    afford::IndexModelViews(views[i]);
  }
  for (size_t i = 0; i < chosen.size(); ++i) {
    afford::RecognitionModel m;
    m.views = &views[i];
    for (const auto& p : chosen[i]->poses.poses) {
      m.stable_ups.push_back(p.up);
      m.stable_probabilities.push_back(p.probability);
    }
    m.stable_pose_groups = std::make_shared<const std::vector<afford::StablePoseGroup>>(
        afford::GroupStablePoses(m.stable_ups, m.stable_probabilities));
    models.push_back(m);
  }

  // The frame: the model on a floor, the camera `distance` away at `eye` height.
  afford::SceneOptions options;
  options.seed = std::stoull(flag("seed", "1"));
  options.table_half_size_m = 6;
  const std::string sensor = flag("sensor", "kinect");
  options.noise = sensor == "realsense" ? afford::RealSenseNoise() : afford::DepthNoiseModel{};
  options.noise.enabled = sensor != "clean";
  double top = 0;
  for (const Eigen::Vector3d& v : truth.mesh.vertices)
    top = std::max(top, (truth.poses.poses[pose].table_from_model * v).z());
  const double distance = std::stod(flag("distance", "3"));
  const double eye = std::stod(flag("eye", "1.2"));
  options.look_at = Eigen::Vector3d(0, 0, top / 2);
  options.camera_distance_m = std::hypot(distance, eye - top / 2);
  options.camera_elevation_rad = std::atan2(eye - top / 2, distance);
  afford::PlacedObject placed;
  placed.model = 0;
  placed.stable_pose = pose;
  placed.yaw_rad = std::stod(flag("yaw", "0.5"));
  std::vector<afford::SceneModel> scene_models;
  for (const SharedMesh* m : chosen) scene_models.push_back({&m->mesh, &m->poses});
  auto scene = afford::RenderScene(scene_models, {placed}, options);
  if (!scene.ok()) {
    std::fprintf(stderr, "render: %s\n", std::string(scene.status().message()).c_str());
    return 1;
  }
  if (!flag("save", "").empty()) {
    std::ofstream(flag("save", ""), std::ios::binary)
        << *afford::EncodeDepthPng(scene->depth_mm, 640, 480);
  }
  std::vector<uint16_t> raw = scene->depth_mm;
  afford::EncodedDepthFrame encoded;
  encoded.camera = options.camera;
  encoded.data = std::string_view(reinterpret_cast<const char*>(raw.data()), raw.size() * 2);
  auto decoded = afford::DecodeDepthFrame(encoded);
  if (!decoded.ok()) return 1;
  const afford::DepthImage& depth = *decoded;
  const afford::OrganizedCloud cloud = afford::BackProject(depth, options.camera);
  auto segmentation = afford::SegmentScene(cloud);
  if (!segmentation.ok()) {
    std::fprintf(stderr, "segmentation: %s\n",
                 std::string(segmentation.status().message()).c_str());
    return 1;
  }
  const Eigen::Isometry3d true_pose = scene->camera_from_object[0];
  std::printf("%s pose %d, %.2f m away, %d pixels in view; %zu clusters:\n", truth.name.c_str(),
              pose, true_pose.translation().norm(), scene->visible_pixels[0],
              segmentation->clusters.size());
  afford::RecognitionOptions recognition;
  std::vector<afford::ClusterOutcome> outcomes;
  auto found =
      afford::RecognizeClusters(cloud, *segmentation, models, recognition, nullptr, &outcomes);
  if (!found.ok()) return 1;
  for (size_t c = 0; c < outcomes.size(); ++c) {
    const auto& o = outcomes[c];
    std::printf(" cluster %zu: %zu px, %s", c, segmentation->clusters[c].size(),
                o.answered ? "answered" : RefusalName(o.refusal));
    if (o.best_tried) {
      std::printf(", best %s score %.3f support %.3f explained %.3f",
                  chosen[o.best_tried->model]->name.c_str(), o.best_tried->score,
                  o.best_tried->model_support, o.best_tried->cluster_explained);
    }
    std::printf("\n");
  }

  // The truth against the cluster holding most of it.
  ri::FrameContext frame(cloud, *segmentation, models, recognition);
  size_t biggest = 0;
  for (size_t c = 1; c < segmentation->clusters.size(); ++c)
    if (segmentation->clusters[c].size() > segmentation->clusters[biggest].size()) biggest = c;
  if (segmentation->clusters.empty()) return 0;
  std::vector<Eigen::Vector3f> points;
  for (int pixel : segmentation->clusters[biggest]) points.push_back(cloud.points[pixel]);
  float z = 0;
  std::vector<Eigen::Vector3f> down = afford::DownsampleToVoxels(points, recognition.views.voxel_m);
  for (const auto& p : down) z += p.z();
  const size_t kept = down.size();
  afford::NearestPoints index(std::move(down));
  std::vector<int> piece_of(cloud.points.size(), -1);
  for (int pixel : segmentation->clusters[biggest]) piece_of[pixel] = 0;
  const ri::ClusterInFrame cluster = ri::ClusterInFrame::Of(
      index, segmentation->SupportOf(static_cast<int>(biggest)), afford::OwnPixels{&piece_of, 0},
      frame.DistanceScale(z / static_cast<float>(std::max<size_t>(kept, 1))));
  std::printf("truth on cluster %zu (distance scale %.2f, support height %.3f m):\n", biggest,
              cluster.distance_scale, frame.LowestOver(cluster.support, 0, true_pose));
  const afford::StandingSize seen = afford::SizeOnSupport(index.points(), cluster.support);
  std::printf("  cluster stands %.3f m high, footprint %.3f x %.3f m; by size:", seen.height_m,
              seen.long_m, seen.short_m);
  for (const ri::SizeFit& fit : ri::SizeCompatibleModels(ri::PoseSizes(frame), cluster, 5))
    std::printf(" %s (%.2f, pose %zu)", chosen[fit.model]->name.c_str(), fit.mismatch,
                fit.poses[0]);
  {
    const afford::StandingSize own = afford::SizeInPose(
        frame.ShapeOf(0).samples, models[0].stable_ups[static_cast<size_t>(pose)]);
    std::printf("\n  the model stands %.3f m high, footprint %.3f x %.3f m\n", own.height_m,
                own.long_m, own.short_m);
  }
  afford::IcpOptions none;
  none.iterations = 0;
  afford::IcpOptions icp;
  icp.iterations = recognition.refinement.icp_iterations;
  icp.max_distance_m = recognition.refinement.icp_max_distance_m * cluster.distance_scale;
  if (auto r = frame.RefineAndVerifyPose(0, cluster, true_pose, none, ri::IcpSource::kInImage))
    PrintVerification("as placed", *r);
  if (auto r = frame.RefineAndVerifyPose(0, cluster, true_pose, icp, ri::IcpSource::kInImage)) {
    PrintVerification("after ICP from it", *r);
    // The size check (FittedScale) at the truth and after ICP, against the depth noise there.
    for (const auto& [what, pose_tried] :
         {std::pair{"as placed", true_pose}, std::pair{"after ICP", r->camera_from_object}}) {
      std::printf("  fits at scale %.3f %s (noise %.1f mm)\n",
                  afford::FittedScale(
                      index.points(), frame.SeenSurface(0, pose_tried),
                      static_cast<float>(afford::kFittedScaleReachAt1mM * cluster.distance_scale)),
                  what,
                  1000 * segmentation->axial_noise_at_1m * pose_tried.translation().squaredNorm());
    }
  }
  // How far the stable-pose search's basin reaches: the truth turned about the support's
  // normal, started and refined as the search starts and refines each of its turns.
  afford::IcpOptions planar = icp;
  planar.plane_normal = cluster.support.normal;
  const Eigen::Vector3d normal = cluster.support.normal.cast<double>();
  std::printf("  the search's steps from the truth turned by:");
  for (const double degrees : {0.0, 5.0, 10.0, 15.0, 20.0, 30.0}) {
    Eigen::Isometry3d turned = true_pose;
    const Eigen::Vector3d centre = true_pose * frame.ShapeOf(0).centroid;
    turned.pretranslate(-centre);
    turned.prerotate(Eigen::AngleAxisd(degrees * M_PI / 180, normal));
    turned.pretranslate(centre);
    const std::optional<ri::SearchStart> start = ri::StartSearchAt(frame, cluster, 0, turned);
    const std::optional<ri::Refined> r =
        start ? frame.RefineAndVerifyPose(0, cluster, start->camera_from_object, planar,
                                          ri::IcpSource::kInImage)
              : std::nullopt;
    std::printf(" %.0f: %s", degrees,
                r ? (std::to_string(start->overlap).substr(0, 5) + " -> " +
                     std::to_string(r->verification.score).substr(0, 5))
                        .c_str()
                  : "none");
  }
  std::printf("\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> flags;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string name = argv[i];
    if (name.rfind("--", 0) != 0) {
      std::fprintf(stderr, "recognition_probe: expected a flag, got %s\n", argv[i]);
      return 2;
    }
    flags[name.substr(2)] = argv[i + 1];
  }
  if (flags.count("model") == 0) {
    std::fprintf(stderr, "usage: recognition_probe --model NAME [--pose K] [--distance M] ...\n");
    return 2;
  }
  return Run(flags);
}
