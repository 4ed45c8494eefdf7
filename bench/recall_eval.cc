// Recall of recognition per setting, through the real server: synthetic frames of the shared
// meshes (../shared/data/meshes, registered in the server as their manifests say) with the
// noise of a Kinect or of a RealSense, in the settings a robot meets:
//   table_near  1-2 table-top objects, the camera 0.4-0.8 m from them
//   table_far   2-4 table-top objects, 1.0-1.6 m
//   floor       one furniture-scale model on a floor, 1-4 m, in each of its likely stable poses
//   stacked     a can or a mug standing on a can
//   occluded    two table-top objects, one partly behind the other
//   border      one table-top object partly outside the image
// An object is scored when at least 70% of it is in view (its pixels against those it has when
// rendered alone on an image large enough to hold it). It is named when an answer gives its
// model at its place (ADD-S under 10% of its diameter); its stable-pose class (upright, upside
// down, side: the pose's up against the manifest's up axis, within 30 degrees) is then checked
// against the answer's stable pose.
//
// Usage:
//   recall_eval run --server ADDR [--data DIR] [--settings table_near,...] [--sensors
//       kinect,realsense] [--frames N] [--seed S] [--misses 1]
//       [--save-dir DIR] [--samples FILE.jsonl] [--stacks-without-step 1]
//       one markdown row per setting and sensor; --misses 1 prints why each miss was missed;
//       --save-dir writes each frame there as SETTING_SENSOR_N-depth.png (millimetres);
//       --samples appends every answer (its confidence, its evidence, whether it is right) and
//       every scored object (whether it was named right) in the lines `confidence_eval report`
//       reads, with SETTING_SENSOR as the world: the calibration of the confidence per setting;
//       --stacks-without-step 1 asks for stacks of objects as wide as each other too

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "absl/strings/str_split.h"
#include "bench/shared_meshes.h"
#include "client/affordance_client.h"
#include "nlohmann/json.hpp"
#include "sim/pose_error.h"
#include "sim/synthetic_scene.h"

namespace pb = ::affordance::v1;
using afford::bench::SharedMesh;

namespace {

constexpr double kMinVisible = 0.7;

const std::set<std::string> kFloorCategories = {"chair", "armchair", "sofa",  "stool",  "bench",
                                                "bed",   "table",    "shelf", "barrel", "bin"};

enum class PoseClass { kUpright, kUpsideDown, kSide };

PoseClass ClassOf(const SharedMesh& m, int pose) {
  const double c = m.poses.poses[pose].up.dot(m.up_axis);
  if (c > std::cos(30 * M_PI / 180)) return PoseClass::kUpright;
  if (c < -std::cos(30 * M_PI / 180)) return PoseClass::kUpsideDown;
  return PoseClass::kSide;
}

struct Truth {
  const SharedMesh* mesh = nullptr;
  afford::PlacedObject placed;
  double visible = 0;  // share of the object in view
};

struct Frame {
  std::vector<Truth> objects;
  afford::SceneOptions options;
};

struct Tally {
  int scored = 0, named = 0, named_any_confidence = 0, class_right = 0;
  int upright_scored = 0, upright_named = 0;
  std::vector<double> ms;
};

// Pixels of `object` rendered alone with the frame's camera on an image three times as large
// (the same centre): how many it would have if nothing hid it and the image held it whole.
int PixelsAlone(const afford::SceneModel& model, const afford::PlacedObject& object,
                afford::SceneOptions options) {
  options.camera.cx_px += options.camera.width_px;
  options.camera.cy_px += options.camera.height_px;
  options.camera.width_px *= 3;
  options.camera.height_px *= 3;
  options.noise.enabled = false;
  options.table_half_size_m = 0;
  afford::PlacedObject alone = object;
  alone.model = 0;
  auto scene = afford::RenderScene({model}, {alone}, options);
  return scene.ok() ? scene->visible_pixels[0] : 0;
}

// The camera `distance` m from a point `height` m above (x, y) on the support, at `eye_height`
// m above the support, from `azimuth`.
void AimCamera(double x, double y, double height, double distance, double eye_height,
               double azimuth, afford::SceneOptions& options) {
  options.look_at = Eigen::Vector3d(x, y, height);
  options.camera_distance_m = std::hypot(distance, eye_height - height);
  options.camera_elevation_rad = std::atan2(eye_height - height, distance);
  options.camera_azimuth_rad = azimuth;
}

int MostProbablePose(const SharedMesh& m, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(0, 1);
  double pick = uniform(rng), sum = 0;
  for (size_t k = 0; k < m.poses.poses.size(); ++k) {
    sum += m.poses.poses[k].probability;
    if (pick <= sum) return static_cast<int>(k);
  }
  return 0;
}

// The pose nearest upright.
int UprightPose(const SharedMesh& m) {
  int best = 0;
  for (size_t k = 0; k < m.poses.poses.size(); ++k)
    if (m.poses.poses[k].up.dot(m.up_axis) > m.poses.poses[best].up.dot(m.up_axis))
      best = static_cast<int>(k);
  return best;
}

double Height(const SharedMesh& m, int pose) {
  double top = 0;
  for (const Eigen::Vector3d& v : m.mesh.vertices)
    top = std::max(top, (m.poses.poses[pose].table_from_model * v).z());
  return top;
}

// The frames of one setting.
std::vector<Frame> MakeFrames(const std::string& setting, const std::vector<SharedMesh>& table,
                              const std::vector<SharedMesh>& floor,
                              const std::vector<const SharedMesh*>& cans, int frames,
                              uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  auto pick = [&](const std::vector<SharedMesh>& from) {
    return &from[static_cast<size_t>(uniform(rng) * from.size()) % from.size()];
  };
  std::vector<Frame> out;
  if (setting == "floor") {
    // Every furniture-scale model upright and in up to two other poses at least 10% probable.
    for (const SharedMesh& m : floor) {
      std::vector<int> poses = {UprightPose(m)};
      for (size_t k = 0; k < m.poses.poses.size() && poses.size() < 3; ++k) {
        if (m.poses.poses[k].probability >= 0.1 && static_cast<int>(k) != poses[0])
          poses.push_back(static_cast<int>(k));
      }
      for (int pose : poses) {
        Frame f;
        f.options.table_half_size_m = 6;
        Truth t;
        t.mesh = &m;
        t.placed.stable_pose = pose;
        t.placed.yaw_rad = uniform(rng) * 2 * M_PI;
        f.objects.push_back(t);
        const double height = Height(m, pose);
        // Far enough that it fits the image (a bed, a bookcase), 1-4 m.
        const double fit =
            1.3 * std::max(height, (m.box.max - m.box.min).maxCoeff()) / (2 * std::tan(0.5 * 0.75));
        const double distance = std::clamp(1 + 3 * uniform(rng), std::min(fit, 4.0), 4.0);
        AimCamera(0, 0, height / 2, distance, 0.9 + 0.6 * uniform(rng), uniform(rng) * 2 * M_PI,
                  f.options);
        out.push_back(f);
      }
    }
    return out;
  }
  for (int i = 0; i < frames; ++i) {
    Frame f;
    f.options.table_half_size_m = 1.5;  // tiled (see RenderScene): the camera may be near it
    const double azimuth = uniform(rng) * 2 * M_PI;
    if (setting == "table_near" || setting == "table_far") {
      const bool near = setting == "table_near";
      const int count =
          near ? 1 + static_cast<int>(uniform(rng) * 2) : 2 + static_cast<int>(uniform(rng) * 3);
      std::vector<afford::SceneModel> models;
      std::vector<const SharedMesh*> chosen;
      for (int k = 0; k < count; ++k) {
        chosen.push_back(pick(table));
        models.push_back({&chosen.back()->mesh, &chosen.back()->poses});
      }
      // RandomLayout places object k as model k when each model is given once.
      std::vector<afford::PlacedObject> layout;
      for (int k = 0; k < count; ++k) {
        auto one = afford::RandomLayout({models[k]}, 1, 0, seed * 7919 + i * 31 + k);
        layout.push_back(one[0]);
      }
      const double spacing = near ? 0.22 : 0.3;
      for (int k = 0; k < count; ++k) {
        Truth t;
        t.mesh = chosen[k];
        t.placed = layout[k];
        t.placed.x_m = (k - (count - 1) / 2.0) * spacing;
        t.placed.y_m = 0;
        f.objects.push_back(t);
      }
      const double distance = near ? 0.4 + 0.4 * uniform(rng) : 1.0 + 0.6 * uniform(rng);
      const double elevation = (25 + 40 * uniform(rng)) * M_PI / 180;
      AimCamera(0, 0, 0.05, distance * std::cos(elevation), distance * std::sin(elevation) + 0.05,
                -M_PI / 2 + 0.5 * (uniform(rng) - 0.5), f.options);
    } else if (setting == "stacked") {
      // A can at the bottom, a can or a mug on it.
      std::vector<const SharedMesh*> bottoms;
      for (const SharedMesh* m : cans)
        if (m->category == "can") bottoms.push_back(m);
      const SharedMesh* bottom =
          bottoms[static_cast<size_t>(uniform(rng) * bottoms.size()) % bottoms.size()];
      const SharedMesh* top = cans[static_cast<size_t>(uniform(rng) * cans.size()) % cans.size()];
      Truth b, t;
      b.mesh = bottom;
      b.placed.stable_pose = UprightPose(*bottom);
      b.placed.yaw_rad = uniform(rng) * 2 * M_PI;
      t.mesh = top;
      t.placed.stable_pose = UprightPose(*top);
      t.placed.yaw_rad = uniform(rng) * 2 * M_PI;
      t.placed.z_m = Height(*bottom, *b.placed.stable_pose);
      t.placed.x_m = 0.01 * (uniform(rng) - 0.5);
      t.placed.y_m = 0.01 * (uniform(rng) - 0.5);
      f.objects = {b, t};
      const double distance = 0.6 + 0.6 * uniform(rng);
      AimCamera(0, 0, t.placed.z_m, distance * 0.85, distance * 0.5 + t.placed.z_m, azimuth,
                f.options);
    } else if (setting == "occluded") {
      // The back object behind the front one as the camera sees it, shifted sideways so
      // that part of it shows.
      const SharedMesh* front = pick(table);
      const SharedMesh* back = pick(table);
      Truth a, b;
      a.mesh = front;
      a.placed.stable_pose = MostProbablePose(*front, rng);
      a.placed.yaw_rad = uniform(rng) * 2 * M_PI;
      b.mesh = back;
      b.placed.stable_pose = MostProbablePose(*back, rng);
      b.placed.yaw_rad = uniform(rng) * 2 * M_PI;
      const double gap = front->diameter_m / 2 + back->diameter_m / 2 + 0.01;
      b.placed.y_m = gap;
      b.placed.x_m = (0.3 + 0.5 * uniform(rng)) * back->diameter_m / 2;
      f.objects = {a, b};
      const double distance = 0.7 + 0.6 * uniform(rng);
      AimCamera(0, gap / 2, 0.05, distance * 0.9, distance * 0.45, -M_PI / 2, f.options);
    } else if (setting == "border") {
      Truth t;
      t.mesh = pick(table);
      t.placed.stable_pose = MostProbablePose(*t.mesh, rng);
      t.placed.yaw_rad = uniform(rng) * 2 * M_PI;
      f.objects = {t};
      const double distance = 0.6 + 0.6 * uniform(rng);
      // Looking beside the object, so that it sits at a random edge of the image.
      const double half_width = distance * 320 / 525;
      const double side = uniform(rng) < 0.5 ? -1 : 1;
      const double shift = half_width - t.mesh->diameter_m * (0.1 + 0.25 * uniform(rng));
      AimCamera(side * shift, 0, 0.05, distance * 0.85, distance * 0.5, -M_PI / 2, f.options);
    }
    out.push_back(f);
  }
  return out;
}

int Run(const std::map<std::string, std::string>& flags) {
  auto flag = [&](const std::string& name, const std::string& fallback) {
    auto it = flags.find(name);
    return it == flags.end() ? fallback : it->second;
  };
  const std::string data = flag("data", "../shared/data");
  const int frames = std::stoi(flag("frames", "20"));
  const uint64_t seed = std::stoull(flag("seed", "1"));
  const bool misses = flag("misses", "0") == "1";
  const bool stacks_without_step = flag("stacks-without-step", "0") == "1";
  const std::string save_dir = flag("save-dir", "");
  std::ofstream samples;
  if (const std::string path = flag("samples", ""); !path.empty()) {
    samples.open(path, std::ios::app);
    if (!samples) {
      std::fprintf(stderr, "recall_eval: cannot write %s\n", path.c_str());
      return 1;
    }
  }
  afford::client::ClientOptions client_options;
  client_options.server = flag("server", "127.0.0.1:50051");
  afford::client::AffordanceClient client(client_options);

  std::vector<SharedMesh> table = afford::bench::LoadSharedMeshes(
      data, {"ycb", "furniture"}, [](const std::string& category, const afford::BoundingBox& b) {
        return kFloorCategories.count(category) == 0 && (b.max - b.min).maxCoeff() <= 0.45;
      });
  std::vector<SharedMesh> floor = afford::bench::LoadSharedMeshes(
      data, {"furniture"}, [](const std::string& category, const afford::BoundingBox&) {
        return kFloorCategories.count(category) > 0;
      });
  std::vector<const SharedMesh*> cans;
  for (const SharedMesh& m : table)
    if (m.source == "ycb" && (m.category == "can" || m.category == "mug")) cans.push_back(&m);
  const std::vector<std::string> sensors =
      absl::StrSplit(flag("sensors", "kinect,realsense"), ',', absl::SkipEmpty());
  const std::vector<std::string> settings =
      absl::StrSplit(flag("settings", "table_near,table_far,floor,stacked,occluded,border"), ',',
                     absl::SkipEmpty());
  // Stacks are of the YCB cans and mug; a data folder without them (a held-out catalogue,
  // bench/catalogue_heldout.py) is scored in the other settings.
  const bool stacks = std::find(settings.begin(), settings.end(), "stacked") != settings.end();
  if (table.empty() || floor.empty() || (stacks && cans.empty())) {
    std::fprintf(stderr, "recall_eval: no meshes under %s/meshes%s\n", data.c_str(),
                 stacks && cans.empty() ? " (stacked needs the YCB cans and mug)" : "");
    return 1;
  }

  std::printf(
      "| setting | sensor | objects | named | named (any confidence) | upright named |"
      " pose class right | median ms |\n|---|---|---|---|---|---|---|---|\n");
  for (const std::string& sensor : sensors) {
    for (const std::string& setting : settings) {
      Tally tally;
      std::vector<Frame> made =
          MakeFrames(setting, table, floor, cans, frames, seed * 100 + (sensor == "realsense"));
      for (size_t fi = 0; fi < made.size(); ++fi) {
        Frame& f = made[fi];
        f.options.seed = seed * 100000 + fi;
        f.options.noise =
            sensor == "realsense" ? afford::RealSenseNoise() : afford::DepthNoiseModel{};
        f.options.noise.enabled = sensor != "clean";  // a check of the pipeline alone
        std::vector<afford::SceneModel> models;
        std::vector<afford::PlacedObject> placed;
        for (size_t k = 0; k < f.objects.size(); ++k) {
          models.push_back({&f.objects[k].mesh->mesh, &f.objects[k].mesh->poses});
          placed.push_back(f.objects[k].placed);
          placed.back().model = static_cast<int>(k);
        }
        auto scene = afford::RenderScene(models, placed, f.options);
        if (!scene.ok()) continue;
        const std::string png = *afford::EncodeDepthPng(scene->depth_mm, f.options.camera.width_px,
                                                        f.options.camera.height_px);
        if (!save_dir.empty()) {
          std::ofstream(
              save_dir + "/" + setting + "_" + sensor + "_" + std::to_string(fi) + "-depth.png",
              std::ios::binary)
              << png;
        }
        pb::RecognizeRequest request = afford::bench::DepthFrameRequest(png, f.options.camera);
        request.mutable_options()->set_min_confidence(0);  // the gate is applied here
        request.mutable_options()->set_stacks_without_step(stacks_without_step);
        pb::RecognizeResponse response;
        const grpc::Status status = client.Recognize(request, &response);
        if (!status.ok()) {
          std::fprintf(stderr, "recall_eval: %s\n", status.error_message().c_str());
          return 1;
        }
        tally.ms.push_back(response.timings().total_ms());
        // Whether an answer puts an object's model at its place (ADD-S under 10% of its
        // diameter), whether that object is scored or not.
        auto names_right = [&](const pb::RecognizedObject& o, size_t k) {
          const Truth& t = f.objects[k];
          return o.model() == t.mesh->name &&
                 afford::AddS(t.mesh->samples, afford::bench::FromProto(o.camera_from_object()),
                              scene->camera_from_object[k]) < 0.1 * t.mesh->diameter_m;
        };
        const std::string world = setting + "_" + sensor;
        if (samples.is_open()) {
          for (const pb::RecognizedObject& o : response.objects()) {
            nlohmann::json truth;  // the object it names right, if any
            for (size_t k = 0; k < f.objects.size(); ++k)
              if (names_right(o, k)) truth = f.objects[k].mesh->name;
            samples << nlohmann::json{{"kind", "answer"},
                                      {"world", world},
                                      {"seed", seed},
                                      {"scene", fi},
                                      {"model", o.model()},
                                      {"truth", truth},
                                      {"right", !truth.is_null()},
                                      {"confidence", o.confidence()},
                                      {"model_support", o.model_support()},
                                      {"cluster_explained", o.cluster_explained()},
                                      {"score_margin", o.evidence().score_margin()},
                                      {"rmse_to_noise", o.evidence().rmse_to_noise()},
                                      {"extents_mismatch", o.evidence().extents_mismatch()}}
                           .dump()
                    << "\n";
          }
        }
        for (size_t k = 0; k < f.objects.size(); ++k) {
          const Truth& t = f.objects[k];
          const int alone = PixelsAlone(models[k], placed[k], f.options);
          const double visible = alone > 0 ? double(scene->visible_pixels[k]) / alone : 0;
          if (visible < kMinVisible) continue;
          ++tally.scored;
          const bool upright =
              ClassOf(*t.mesh, t.placed.stable_pose.value_or(0)) == PoseClass::kUpright;
          tally.upright_scored += upright;
          const pb::RecognizedObject* found = nullptr;
          for (const pb::RecognizedObject& o : response.objects()) {
            if (names_right(o, k)) found = &o;
          }
          if (samples.is_open()) {
            samples << nlohmann::json{{"kind", "registered"},
                                      {"world", world},
                                      {"seed", seed},
                                      {"scene", fi},
                                      {"object", t.mesh->name},
                                      {"named", found != nullptr && found->confidence() >= 0.5},
                                      {"named_right",
                                       found != nullptr && found->confidence() >= 0.5}}
                           .dump()
                    << "\n";
          }
          if (found != nullptr) {
            ++tally.named_any_confidence;
            if (found->confidence() >= 0.5) {
              ++tally.named;
              tally.upright_named += upright;
              if (found->has_stable_pose() &&
                  found->stable_pose() < static_cast<int>(t.mesh->poses.poses.size()) &&
                  ClassOf(*t.mesh, found->stable_pose()) ==
                      ClassOf(*t.mesh, t.placed.stable_pose.value_or(0))) {
                ++tally.class_right;
              }
              continue;
            }
          }
          if (!misses) continue;
          std::ostringstream why;
          if (found != nullptr) why << "named with confidence " << found->confidence();
          for (const pb::RecognizedObject& o : response.objects())
            if (&o != found) why << " [answer " << o.model() << " " << o.confidence() << "]";
          for (const pb::UnknownObject& u : response.unknown_objects()) {
            why << " [unknown " << u.cluster_points() << " px: " << u.reason() << "]";
          }
          static const char* const kClassNames[] = {"upright", "upside down", "side"};
          std::printf(
              "miss %s %s frame %zu: %s pose %d (%s), %.0f%% visible, %.2f m:%s (%d clusters)\n",
              setting.c_str(), sensor.c_str(), fi, t.mesh->name.c_str(),
              t.placed.stable_pose.value_or(-1),
              kClassNames[static_cast<int>(ClassOf(*t.mesh, t.placed.stable_pose.value_or(0)))],
              100 * visible, scene->camera_from_object[k].translation().norm(), why.str().c_str(),
              response.clusters());
        }
      }
      std::sort(tally.ms.begin(), tally.ms.end());
      auto share = [&](int n) { return tally.scored ? double(n) / tally.scored : 0.0; };
      std::printf("| %s | %s | %d | %.2f | %.2f | %d of %d | %.2f | %.0f |\n", setting.c_str(),
                  sensor.c_str(), tally.scored, share(tally.named),
                  share(tally.named_any_confidence), tally.upright_named, tally.upright_scored,
                  tally.named ? double(tally.class_right) / tally.named : 0.0,
                  tally.ms.empty() ? 0.0 : tally.ms[tally.ms.size() / 2]);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) != "run") {
    std::fprintf(stderr, "usage: recall_eval run --server ADDR [...] (see the source)\n");
    return 2;
  }
  std::map<std::string, std::string> flags;
  for (int i = 2; i + 1 < argc; i += 2) {
    std::string name = argv[i];
    if (name.rfind("--", 0) != 0) {
      std::fprintf(stderr, "recall_eval: expected a flag, got %s\n", argv[i]);
      return 2;
    }
    flags[name.substr(2)] = argv[i + 1];
  }
  return Run(flags);
}
