// Paper 000's Fig. 7 and Table I through the real server: synthetic table-top frames with
// ground truth (core/synthetic_scene: the demo models in random stable poses and some tilted
// out of them, a camera on a viewing sphere, Kinect-like depth noise) sent to Recognize; the
// answers scored for recognition rate, pose error (rotation, translation, ADD-S), stable-pose
// accuracy and affordance accuracy, all and non-hidden only.
//
// Usage:
//   recognition_eval write-models DIR          the demo models as PLY files, to register
//   recognition_eval run --server ADDR [--scenes N] [--seed S] [--out DIR] [--json FILE]
//                        [--descriptor cvfh] [--k 5] [--label LABEL]
// `run` takes the ground-truth affordance states of every stable pose from the server
// (GetModel: operator labels, geometry), so run it once with the models labelled (affordances
// "with operator labels") and once with their labels cleared and classifiers trained on other
// models ("learned"); bench/recognition_eval.sh does both.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include <nlohmann/json.hpp>

#include "client/affordance_client.h"
#include "core/mesh_io.h"
#include "core/model_analysis.h"
#include "core/procedural_meshes.h"
#include "core/surface_sampling.h"
#include "core/synthetic_scene.h"

namespace fs = std::filesystem;
namespace pb = ::affordance::v1;
using nlohmann::json;

namespace {

const std::vector<std::string> kModels = {"box", "can", "ball", "mug", "bowl", "bottle"};
const char* const kAffordances[] = {"rollable",       "containment",    "liquid-containment",
                                    "unstable",       "stackable-onto", "sittable"};

struct EvalModel {
  std::string name;
  std::string ply;
  afford::TriangleMesh mesh;
  afford::StablePoseResult poses;
  std::vector<Eigen::Vector3d> samples;  // for ADD-S
  // Ground truth per pose, per affordance: AVAILABLE, HIDDEN or ABSENT (from the server).
  std::vector<std::array<pb::AffordanceState, 6>> truth;
};

std::vector<EvalModel> LoadModels() {
  std::vector<EvalModel> out;
  for (const afford::DemoModel& demo : afford::MakeDemoModels()) {
    if (std::find(kModels.begin(), kModels.end(), demo.name) == kModels.end()) continue;
    EvalModel m;
    m.name = demo.name;
    m.ply = afford::WritePlyBinary(demo.mesh);
    afford::ModelAnalysisOptions options;
    options.import.format = "ply";
    auto analysis = afford::AnalyzeModel(m.ply, options);
    if (!analysis.ok()) continue;
    m.mesh = analysis->imported.mesh;
    m.poses = analysis->stable;
    m.samples = afford::SampleSurface(m.mesh, 400, 5).points;
    out.push_back(std::move(m));
  }
  return out;
}

double AddS(const EvalModel& m, const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth) {
  double sum = 0;
  for (const auto& p : m.samples) {
    const Eigen::Vector3d a = estimate * p;
    double best = 1e9;
    for (const auto& q : m.samples) best = std::min(best, (a - truth * q).squaredNorm());
    sum += std::sqrt(best);
  }
  return sum / m.samples.size();
}

bool SamePose(const EvalModel& m, int a, int b) {
  const auto& pa = m.poses.poses[a];
  const auto& pb_ = m.poses.poses[b];
  return std::abs(pa.support_area_m2 - pb_.support_area_m2) < 1e-6 &&
         std::abs(pa.com_height_m - pb_.com_height_m) < 1e-6;
}

struct Counter {
  int right = 0, total = 0;
  void Add(bool ok) {
    right += ok;
    ++total;
  }
  double Rate() const { return total ? static_cast<double>(right) / total : 0; }
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int Run(const std::map<std::string, std::string>& flags) {
  auto flag = [&](const std::string& name, const std::string& fallback) {
    auto it = flags.find(name);
    return it == flags.end() ? fallback : it->second;
  };
  afford::client::ClientOptions client_options;
  client_options.server = flag("server", "127.0.0.1:50051");
  afford::client::AffordanceClient client(client_options);
  const int scenes = std::stoi(flag("scenes", "40"));
  const uint64_t seed = std::stoull(flag("seed", "1"));
  const std::string out_dir = flag("out", "");
  if (!out_dir.empty()) fs::create_directories(out_dir);

  std::vector<EvalModel> models = LoadModels();
  for (EvalModel& m : models) {
    pb::Model model;
    const grpc::Status status = client.GetModel(m.name, &model);
    if (!status.ok()) {
      std::fprintf(stderr, "recognition_eval: model %s: %s\n", m.name.c_str(),
                   status.error_message().c_str());
      return 1;
    }
    if (model.recognition_views() != "ready") {
      std::fprintf(stderr, "recognition_eval: views of %s are %s; wait for them\n", m.name.c_str(),
                   model.recognition_views().c_str());
      return 1;
    }
    if (model.stable_poses_size() != static_cast<int>(m.poses.poses.size())) {
      std::fprintf(stderr, "recognition_eval: %s has %d poses in the server, %zu here\n",
                   m.name.c_str(), model.stable_poses_size(), m.poses.poses.size());
      return 1;
    }
    for (const pb::StablePose& p : model.stable_poses()) {
      std::array<pb::AffordanceState, 6> states{};
      for (const pb::AffordanceValue& a : p.affordances()) {
        states[static_cast<int>(a.affordance()) - 1] = a.state();
      }
      m.truth.push_back(states);
    }
  }
  std::vector<afford::SceneModel> scene_models;
  for (const EvalModel& m : models) scene_models.push_back({&m.mesh, &m.poses});

  Counter recognised, stable_pose, affordance_all, affordance_visible;
  std::vector<double> rotation_deg, translation_mm, add_s_mm, server_ms, round_trip_ms;
  std::array<Counter, 6> per_affordance;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  for (int s = 0; s < scenes; ++s) {
    const int count = 3 + static_cast<int>(uniform(rng) * 4);  // 3..6 objects
    const auto placed = afford::RandomLayout(scene_models, count, 0.15, seed * 1000 + s);
    afford::SceneOptions options;
    options.seed = seed * 1000 + s;
    options.camera_distance_m = 0.9 + 0.4 * uniform(rng);
    options.camera_elevation_rad = (35 + 35 * uniform(rng)) * M_PI / 180;
    options.camera_azimuth_rad = uniform(rng) * 2 * M_PI;
    auto scene = afford::RenderScene(scene_models, placed, options);
    if (!scene.ok()) {
      std::fprintf(stderr, "recognition_eval: %s\n", std::string(scene.status().message()).c_str());
      return 1;
    }
    auto png = afford::EncodeDepthPng(scene->depth_mm, 640, 480);
    pb::RecognizeRequest request;
    pb::DepthFrame* frame = request.mutable_frame();
    frame->set_width_px(640);
    frame->set_height_px(480);
    frame->set_encoding(pb::DEPTH_PNG16);
    frame->set_depth_units_per_m(1000);
    frame->set_data(*png);
    frame->mutable_intrinsics()->set_fx_px(options.camera.fx_px);
    frame->mutable_intrinsics()->set_fy_px(options.camera.fy_px);
    frame->mutable_intrinsics()->set_cx_px(options.camera.cx_px);
    frame->mutable_intrinsics()->set_cy_px(options.camera.cy_px);
    for (const std::string& name : kModels) request.mutable_options()->add_models(name);
    request.mutable_options()->set_view_descriptor(flag("descriptor", "cvfh"));
    request.mutable_options()->set_k_neighbours(std::stoi(flag("k", "5")));
    pb::RecognizeResponse response;
    const auto start = std::chrono::steady_clock::now();
    const grpc::Status status = client.Recognize(request, &response);
    round_trip_ms.push_back(std::chrono::duration<double, std::milli>(
                                std::chrono::steady_clock::now() - start).count());
    if (!status.ok()) {
      std::fprintf(stderr, "recognition_eval: scene %d: %s\n", s, status.error_message().c_str());
      return 1;
    }
    server_ms.push_back(response.timings().total_ms());
    json truth_json = json::array();
    std::vector<bool> used(response.objects_size(), false);
    for (size_t i = 0; i < placed.size(); ++i) {
      const EvalModel& m = models[placed[i].model];
      const Eigen::Isometry3d& true_pose = scene->camera_from_object[i];
      truth_json.push_back({{"model", m.name},
                            {"stable_pose", placed[i].stable_pose ? json(*placed[i].stable_pose) : json()},
                            {"visible_pixels", scene->visible_pixels[i]}});
      // Objects mostly hidden or out of the picture are not expected to be found.
      if (scene->visible_pixels[i] < 800) continue;
      int match = -1;
      double nearest = 0.03;
      for (int o = 0; o < response.objects_size(); ++o) {
        const auto& t = response.objects(o).camera_from_object().m();
        const double d = (true_pose.translation() - Eigen::Vector3d(t[3], t[7], t[11])).norm();
        if (!used[o] && response.objects(o).model() == m.name && d < nearest) {
          nearest = d;
          match = o;
        }
      }
      recognised.Add(match >= 0);
      // Truth per affordance: the pose's states; out of every stable pose, what the model
      // affords somewhere is hidden.
      std::array<pb::AffordanceState, 6> truth_states{};
      for (int a = 0; a < 6; ++a) {
        if (placed[i].stable_pose) {
          truth_states[a] = m.truth[*placed[i].stable_pose][a];
        } else {
          bool anywhere = false;
          for (const auto& pose : m.truth) anywhere |= pose[a] == pb::AVAILABLE;
          truth_states[a] = anywhere ? pb::HIDDEN : pb::ABSENT;
        }
      }
      if (match < 0) {
        stable_pose.Add(false);
        for (int a = 0; a < 6; ++a) {
          affordance_all.Add(false);
          per_affordance[a].Add(false);
          if (truth_states[a] != pb::HIDDEN) affordance_visible.Add(false);
        }
        continue;
      }
      used[match] = true;
      const pb::RecognizedObject& object = response.objects(match);
      Eigen::Matrix4d m4;
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) m4(r, c) = object.camera_from_object().m(4 * r + c);
      }
      const Eigen::Isometry3d estimate(m4);
      translation_mm.push_back(1000 * (estimate.translation() - true_pose.translation()).norm());
      rotation_deg.push_back(Eigen::AngleAxisd(estimate.linear().transpose() * true_pose.linear()).angle() *
                             180 / M_PI);
      add_s_mm.push_back(1000 * AddS(m, estimate, true_pose));
      const bool pose_ok = placed[i].stable_pose
                               ? object.has_stable_pose() && SamePose(m, object.stable_pose(), *placed[i].stable_pose)
                               : !object.has_stable_pose();
      stable_pose.Add(pose_ok);
      for (int a = 0; a < 6; ++a) {
        const bool ok = object.affordances(a).value().state() == truth_states[a];
        affordance_all.Add(ok);
        per_affordance[a].Add(ok);
        if (truth_states[a] != pb::HIDDEN) affordance_visible.Add(ok);
      }
    }
    if (!out_dir.empty()) {
      char name[64];
      std::snprintf(name, sizeof(name), "%04d", s);
      std::ofstream(fs::path(out_dir) / (std::string(name) + "-depth.png"), std::ios::binary) << *png;
      std::ofstream(fs::path(out_dir) / (std::string(name) + "-truth.json")) << truth_json.dump(1);
    }
    std::fprintf(stderr, "\rscene %d/%d: recognised %d/%d so far", s + 1, scenes, recognised.right,
                 recognised.total);
  }
  std::fprintf(stderr, "\n");
  const std::string label = flag("label", "run");
  json result = {{"label", label},
                 {"scenes", scenes},
                 {"objects", recognised.total},
                 {"recognition_rate", recognised.Rate()},
                 {"stable_pose_accuracy", stable_pose.Rate()},
                 {"affordance_accuracy_all", affordance_all.Rate()},
                 {"affordance_accuracy_non_hidden", affordance_visible.Rate()},
                 {"median_rotation_error_deg", Median(rotation_deg)},
                 {"median_translation_error_mm", Median(translation_mm)},
                 {"median_add_s_mm", Median(add_s_mm)},
                 {"median_server_ms", Median(server_ms)},
                 {"median_round_trip_ms", Median(round_trip_ms)}};
  for (int a = 0; a < 6; ++a) result["affordance_accuracy"][kAffordances[a]] = per_affordance[a].Rate();
  std::printf("| %s | %d | %.3f | %.3f | %.3f | %.3f | %.1f | %.1f | %.1f | %.0f |\n", label.c_str(),
              recognised.total, recognised.Rate(), stable_pose.Rate(), affordance_all.Rate(),
              affordance_visible.Rate(), Median(rotation_deg), Median(translation_mm),
              Median(add_s_mm), Median(round_trip_ms));
  const std::string json_path = flag("json", "");
  if (!json_path.empty()) std::ofstream(json_path) << result.dump(2) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: recognition_eval write-models DIR | run --server ADDR ...\n");
    return 2;
  }
  const std::string command = argv[1];
  if (command == "write-models" && argc == 3) {
    fs::create_directories(argv[2]);
    for (const EvalModel& m : LoadModels()) {
      std::ofstream(fs::path(argv[2]) / (m.name + ".ply"), std::ios::binary) << m.ply;
    }
    return 0;
  }
  if (command != "run") {
    std::fprintf(stderr, "recognition_eval: unknown command '%s'\n", command.c_str());
    return 2;
  }
  std::map<std::string, std::string> flags;
  for (int i = 2; i + 1 < argc; i += 2) {
    std::string name = argv[i];
    if (name.rfind("--", 0) != 0) {
      std::fprintf(stderr, "recognition_eval: unexpected '%s'\n", argv[i]);
      return 2;
    }
    flags[name.substr(2)] = argv[i + 1];
  }
  return Run(flags);
}
