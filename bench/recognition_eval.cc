// Paper 000's Fig. 7 and Table I through the real server: synthetic table-top frames with
// ground truth (core/synthetic_scene: the demo models in random stable poses and some tilted
// out of them, a camera on a viewing sphere, Kinect-like depth noise) sent to Recognize; the
// answers scored for recognition rate, pose error (rotation, translation, ADD-S), stable-pose
// accuracy and affordance accuracy, all and non-hidden only.
//
// Usage:
//   recognition_eval write-models DIR          the demo models as PLY files, to register
//   recognition_eval write-models DIR VARIANTS  ... and VARIANTS scaled copies (a big catalogue)
//   recognition_eval speed --server ADDR [--frames N] [--clients C] [--objects 6]
//       end-to-end latency (median, 90th percentile), the server's split by stage, throughput
//   recognition_eval run --server ADDR [--scenes N] [--seed S] [--out DIR] [--json FILE]
//                        [--descriptor cvfh] [--k 5] [--label LABEL] [--verbose 1]
//       --verbose 1: each missed object, and how far off the answers of its model were
// `run` takes the ground-truth affordance states of every stable pose from the server
// (GetModel: operator labels, geometry), so run it once with the models labelled (affordances
// "with operator labels") and once with their labels cleared and classifiers trained on other
// models ("learned"); bench/recognition_eval.sh does both.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "client/affordance_client.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "core/geometry/surface_sampling.h"
#include "core/stable_poses/model_analysis.h"
#include "sim/demo_models.h"
#include "sim/pose_error.h"
#include "sim/synthetic_scene.h"

namespace fs = std::filesystem;
namespace pb = ::affordance::v1;
using nlohmann::json;

namespace {

const std::vector<std::string> kModels = {"box", "can", "ball", "mug", "bowl", "bottle"};
const char* const kAffordances[] = {"rollable", "containment",    "liquid-containment",
                                    "unstable", "stackable-onto", "sittable"};

struct EvalModel {
  std::string name;
  std::string ply;
  afford::TriangleMesh mesh;
  afford::StablePoseResult poses;
  std::vector<Eigen::Vector3d> samples;  // for ADD-S
  // The bounding box's centre: symmetric objects (a ball, a box on either face) have many
  // right rotations, and their origin moves with the rotation; their centre does not.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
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
    const afford::BoundingBox box = afford::ComputeBoundingBox(m.mesh.vertices);
    m.centre = (box.min + box.max) / 2;
    out.push_back(std::move(m));
  }
  return out;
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

pb::RecognizeRequest FrameRequest(const std::string& png, const afford::SceneOptions& options) {
  pb::RecognizeRequest request;
  pb::DepthFrame* frame = request.mutable_frame();
  frame->set_width_px(options.camera.width_px);
  frame->set_height_px(options.camera.height_px);
  frame->set_encoding(pb::DEPTH_PNG16);
  frame->set_depth_units_per_m(1000);
  frame->set_data(png);
  frame->mutable_intrinsics()->set_fx_px(options.camera.fx_px);
  frame->mutable_intrinsics()->set_fy_px(options.camera.fy_px);
  frame->mutable_intrinsics()->set_cx_px(options.camera.cx_px);
  frame->mutable_intrinsics()->set_cy_px(options.camera.cy_px);
  return request;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

// End-to-end latency and throughput: frames of 6 objects against every model in the server.
int Speed(const std::map<std::string, std::string>& flags) {
  auto flag = [&](const std::string& name, const std::string& fallback) {
    auto it = flags.find(name);
    return it == flags.end() ? fallback : it->second;
  };
  const int frames = std::stoi(flag("frames", "30"));
  const int clients = std::stoi(flag("clients", "1"));
  const int objects = std::stoi(flag("objects", "6"));
  std::vector<EvalModel> models = LoadModels();
  std::vector<afford::SceneModel> scene_models;
  for (const EvalModel& m : models) scene_models.push_back({&m.mesh, &m.poses});
  std::vector<pb::RecognizeRequest> requests;
  for (int f = 0; f < frames; ++f) {
    afford::SceneOptions options;
    options.seed = 500 + f;
    options.camera_distance_m = 1.1;
    auto scene = afford::RenderScene(
        scene_models, afford::RandomLayout(scene_models, objects, 0, 500 + f), options);
    if (!scene.ok()) return 1;
    requests.push_back(FrameRequest(*afford::EncodeDepthPng(scene->depth_mm, 640, 480), options));
    requests.back().mutable_options()->set_view_descriptor(flag("descriptor", "cvfh"));
  }
  afford::client::ClientOptions client_options;
  client_options.server = flag("server", "127.0.0.1:50051");
  pb::ListModelsResponse listed;
  afford::client::AffordanceClient(client_options).ListModels("", &listed);
  std::mutex mutex;
  std::vector<double> round_trip, decode, segment, recognise, affordances, total;
  int found = 0;
  std::atomic<int> next{0};
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&] {
      afford::client::AffordanceClient client(client_options);
      for (int i = next++; i < frames * std::max(1, clients); i = next++) {
        pb::RecognizeResponse response;
        const auto sent = std::chrono::steady_clock::now();
        if (!client.Recognize(requests[i % frames], &response).ok()) continue;
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - sent)
                .count();
        std::lock_guard<std::mutex> lock(mutex);
        round_trip.push_back(ms);
        decode.push_back(response.timings().decode_ms());
        segment.push_back(response.timings().segment_ms());
        recognise.push_back(response.timings().recognize_ms());
        affordances.push_back(response.timings().affordances_ms());
        total.push_back(response.timings().total_ms());
        found += response.objects_size();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("| %d | %d | %zu | %.0f | %.0f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.2f |\n",
              listed.models_size(), clients, round_trip.size(), Median(round_trip),
              Percentile(round_trip, 0.9), Median(decode), Median(segment), Median(recognise),
              Median(affordances), Median(total), round_trip.size() / seconds,
              static_cast<double>(found) / std::max<size_t>(round_trip.size(), 1));
  return 0;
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
  std::map<std::string, Counter> per_model;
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
    round_trip_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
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
      truth_json.push_back(
          {{"model", m.name},
           {"stable_pose", placed[i].stable_pose ? json(*placed[i].stable_pose) : json()},
           {"visible_pixels", scene->visible_pixels[i]}});
      // Objects mostly hidden or out of the picture are not expected to be found.
      if (scene->visible_pixels[i] < 800) continue;
      int match = -1;
      double nearest = 0.03;
      for (int o = 0; o < response.objects_size(); ++o) {
        Eigen::Matrix4d t;
        for (int r = 0; r < 16; ++r)
          t(r / 4, r % 4) = response.objects(o).camera_from_object().m(r);
        const double d = (true_pose * m.centre - Eigen::Isometry3d(t) * m.centre).norm();
        if (!used[o] && response.objects(o).model() == m.name && d < nearest) {
          nearest = d;
          match = o;
        }
      }
      recognised.Add(match >= 0);
      per_model[m.name].Add(match >= 0);
      if (match < 0 && flags.count("verbose")) {
        // What was answered, and for answers of the same model how far off they were: a miss
        // by 4 cm is a wrong pose, a miss by 20 cm another object taken for this one.
        std::string found;
        for (const auto& o : response.objects()) {
          found += " " + o.model();
          if (o.model() != m.name) continue;
          Eigen::Matrix4d t;
          for (int r = 0; r < 16; ++r) t(r / 4, r % 4) = o.camera_from_object().m(r);
          const Eigen::Isometry3d estimate(t);
          char off[96];
          std::snprintf(
              off, sizeof(off), "(%.0f mm, %.0f deg, ADD-S %.0f mm)",
              1000 * (true_pose * m.centre - estimate * m.centre).norm(),
              Eigen::AngleAxisd(estimate.linear().transpose() * true_pose.linear()).angle() * 180 /
                  M_PI,
              1000 * afford::AddS(m.samples, estimate, true_pose));
          found += off;
        }
        std::fprintf(stderr, "\nscene %d: missed %s (pose %d, %d px); found%s\n", s, m.name.c_str(),
                     placed[i].stable_pose.value_or(-1), scene->visible_pixels[i], found.c_str());
      }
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
      translation_mm.push_back(1000 * (estimate * m.centre - true_pose * m.centre).norm());
      rotation_deg.push_back(
          Eigen::AngleAxisd(estimate.linear().transpose() * true_pose.linear()).angle() * 180 /
          M_PI);
      add_s_mm.push_back(1000 * afford::AddS(m.samples, estimate, true_pose));
      const bool pose_ok = placed[i].stable_pose
                               ? object.has_stable_pose() &&
                                     SamePose(m, object.stable_pose(), *placed[i].stable_pose)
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
      std::ofstream(fs::path(out_dir) / (std::string(name) + "-depth.png"), std::ios::binary)
          << *png;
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
                 {"median_centre_error_mm", Median(translation_mm)},
                 {"median_add_s_mm", Median(add_s_mm)},
                 {"median_server_ms", Median(server_ms)},
                 {"median_round_trip_ms", Median(round_trip_ms)}};
  for (int a = 0; a < 6; ++a)
    result["affordance_accuracy"][kAffordances[a]] = per_affordance[a].Rate();
  for (const auto& [name, counter] : per_model)
    result["recognition_rate_by_model"][name] = counter.Rate();
  std::printf("| %s | %d | %.3f | %.3f | %.3f | %.3f | %.1f | %.1f | %.1f | %.0f |\n",
              label.c_str(), recognised.total, recognised.Rate(), stable_pose.Rate(),
              affordance_all.Rate(), affordance_visible.Rate(), Median(rotation_deg),
              Median(translation_mm), Median(add_s_mm), Median(round_trip_ms));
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
  if (command == "write-models" && (argc == 3 || argc == 4)) {
    // With VARIANTS: that many more models, the demo models scaled by 0.7 .. 1.3 (a large
    // catalogue of similar objects, for the speed benchmark).
    fs::create_directories(argv[2]);
    const int variants = argc == 4 ? std::stoi(argv[3]) : 0;
    for (const afford::DemoModel& demo : afford::MakeDemoModels()) {
      if (std::find(kModels.begin(), kModels.end(), demo.name) == kModels.end()) continue;
      std::ofstream(fs::path(argv[2]) / (demo.name + ".ply"), std::ios::binary)
          << afford::WritePlyBinary(demo.mesh);
    }
    const auto demos = afford::MakeDemoModels();
    std::vector<afford::DemoModel> table_top;
    for (const auto& d : demos) {
      if (std::find(kModels.begin(), kModels.end(), d.name) != kModels.end())
        table_top.push_back(d);
    }
    for (int v = 0; v < variants; ++v) {
      afford::TriangleMesh mesh = table_top[v % table_top.size()].mesh;
      const double scale = 0.7 + 0.6 * (v + 0.5) / variants;
      for (Eigen::Vector3d& p : mesh.vertices) p *= scale;
      char name[96];
      std::snprintf(name, sizeof(name), "%s_v%03d.ply",
                    table_top[v % table_top.size()].name.c_str(), v);
      std::ofstream(fs::path(argv[2]) / name, std::ios::binary) << afford::WritePlyBinary(mesh);
    }
    return 0;
  }
  if (command != "run" && command != "speed") {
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
  return command == "speed" ? Speed(flags) : Run(flags);
}
