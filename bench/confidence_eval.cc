// Calibration of the answers' confidence, and unknown objects, through the real server:
// synthetic table-top frames of the shared meshes where only some of the objects in view are
// registered (the request's `models`), the others standing there as distractors. Every answer
// is judged right when its model is the object's and the stable pose it rests in is the
// object's: the same pose, or one linked to it by poses whose ups lie within 20 degrees, or
// one that puts the surface where the object's is (ADD-S below 10% of the diameter: a
// symmetric object turned about its symmetry).
//
// The meshes are split into two worlds by category, so that a fit on one world is checked on
// objects of categories it never saw:
//   world a: mug, bottle, cup, ball, vase, pot     world b: bowl, can, pitcher, glass, carton,
//   plate
// In each world some categories are registered and the rest are distractors, and where a
// category has meshes of both sources the YCB one is registered and the catalogue's is a
// distractor (a look-alike: another mug is not this mug).
//
// The sensor's noise is a Kinect's times 1-2.5, drawn per frame, and each object is rendered
// from its mesh stretched by up to 3% per axis (--as-made): real objects are not their models.
//
// Usage:
//   confidence_eval manifest DATA OUT.csv     the meshes of both worlds, to register
//   confidence_eval run --server ADDR --data DATA --world a|b [--scenes N] [--seed S]
//                       [--as-made 0.03] [--distractors DIR]
//       prints one JSON line per answer and per distractor in view; --distractors adds the
//       world's table-top meshes of another data folder as distractors (world "a+held-out")
//   confidence_eval fit SAMPLES.jsonl [--world a|b|all]   fits the confidence model
//   confidence_eval report SAMPLES.jsonl [--png OUT.png] [--fit-on a]
//       calibration per world and unknown objects, of the server's confidences or (--fit-on)
//       of a model fitted on one world's answers (or all)

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <tuple>

#include "bench/shared_meshes.h"
#include "client/affordance_client.h"
#include "core/geometry/surface_sampling.h"
#include "core/recognition/confidence.h"
#include "core/stable_poses/model_analysis.h"
#include "sim/pose_error.h"
#include "sim/synthetic_scene.h"

namespace fs = std::filesystem;
namespace pb = ::affordance::v1;
using nlohmann::json;

namespace {

struct WorldPlan {
  std::set<std::string> categories;
  std::set<std::string> registered;  // categories whose meshes are registered (YCB ones only
                                     // where the category has YCB meshes)
};

const std::map<std::string, WorldPlan>& Worlds() {
  static const std::map<std::string, WorldPlan> worlds = {
      {"a", {{"mug", "bottle", "cup", "ball", "vase", "pot"}, {"mug", "bottle", "cup", "ball"}}},
      {"b",
       {{"bowl", "can", "pitcher", "glass", "carton", "plate"},
        {"bowl", "can", "pitcher", "glass"}}},
  };
  return worlds;
}

constexpr double kMaxTableTopM = 0.45;  // larger meshes are furniture, not table-top objects
constexpr double kMinConfidence = 0.5;  // the service's default min_confidence

struct Mesh : afford::bench::SharedMesh {
  std::string world;
  bool registered = false;
};

// The table-top meshes of both worlds, analysed as the server analyses them.
std::vector<Mesh> LoadMeshes(const fs::path& data) {
  std::vector<Mesh> out;
  auto in_a_world = [](const std::string& category) {
    for (const auto& [world, plan] : Worlds())
      if (plan.categories.count(category)) return true;
    return false;
  };
  for (afford::bench::SharedMesh& shared : afford::bench::LoadSharedMeshes(
           data, {"ycb", "furniture"},
           [&](const std::string&category, const afford::BoundingBox&box) {
             return in_a_world(category) && (box.max - box.min).maxCoeff() <= kMaxTableTopM;
           })) {
    for (const auto& [world, plan] : Worlds()) {
      if (plan.categories.count(shared.category) == 0) continue;
      Mesh m;
      static_cast<afford::bench::SharedMesh&>(m) = shared;
      m.world = world;
      out.push_back(std::move(m));
    }
  }
  // Registered: the world's registered categories, the YCB mesh where the category has one.
  std::set<std::string> with_ycb;
  for (const Mesh& m : out)
    if (m.source == "ycb") with_ycb.insert(m.category);
  for (Mesh& m : out) {
    m.registered = Worlds().at(m.world).registered.count(m.category) > 0 &&
                   (m.source == "ycb" || with_ycb.count(m.category) == 0);
  }
  return out;
}

int WriteManifest(const fs::path& data, const fs::path& out_path) {
  std::ofstream out(out_path);
  out << "file,model_name,category,scale_to_m\n";
  for (const Mesh& m : LoadMeshes(data)) {
    out << fs::absolute(m.file).string() << "," << m.name << "," << m.category << ","
        << m.scale_to_m << "\n";
  }
  return out ? 0 : 1;
}

// The placed object most of whose pixels lie around `pixel` (-1: none).
int ObjectAt(const afford::SyntheticScene& scene, int width, int height,
             const Eigen::Vector2d& px) {
  std::map<int, int> votes;
  for (int dy = -4; dy <= 4; ++dy) {
    for (int dx = -4; dx <= 4; ++dx) {
      const int x = static_cast<int>(std::lround(px.x())) + dx;
      const int y = static_cast<int>(std::lround(px.y())) + dy;
      if (x < 0 || y < 0 || x >= width || y >= height) continue;
      const int object = scene.object_index[static_cast<size_t>(y) * width + x];
      if (object >= 0) ++votes[object];
    }
  }
  int best = -1, most = 0;
  for (const auto& [object, count] : votes) {
    if (count > most) best = object, most = count;
  }
  return best;
}

int Run(const std::map<std::string, std::string>& flags) {
  auto flag = [&](const std::string& name, const std::string& fallback) {
    auto it = flags.find(name);
    return it == flags.end() ? fallback : it->second;
  };
  const std::string world = flag("world", "a");
  const int scenes = std::stoi(flag("scenes", "30"));
  const uint64_t seed = std::stoull(flag("seed", "1"));
  const double as_made = std::stod(flag("as-made", "0.03"));
  afford::client::ClientOptions client_options;
  client_options.server = flag("server", "127.0.0.1:50051");
  afford::client::AffordanceClient client(client_options);

  std::vector<Mesh> meshes;
  for (Mesh& m : LoadMeshes(flag("data", "../shared/data")))
    if (m.world == world) meshes.push_back(std::move(m));
  // Distractors nobody tuned on: the table-top meshes of the world's categories in another
  // data folder (bench/catalogue_heldout.py), never registered. Their lines carry the world as
  // "a+held-out".
  std::string world_label = world;
  if (const std::string more = flag("distractors", ""); !more.empty()) {
    const WorldPlan& plan = Worlds().at(world);
    for (afford::bench::SharedMesh& other : afford::bench::LoadSharedMeshes(
             more, {"furniture"}, [&](const std::string&category, const afford::BoundingBox&box) {
               return plan.categories.count(category) > 0 &&
                      (box.max - box.min).maxCoeff() <= kMaxTableTopM;
             })) {
      Mesh m;
      static_cast<afford::bench::SharedMesh&>(m) = std::move(other);
      m.world = world;
      meshes.push_back(std::move(m));
    }
    world_label = world + "+held-out";
  }
  // The server's stable poses and their groups, per registered model.
  std::map<std::string, std::vector<Eigen::Vector3d>> server_ups;
  std::map<std::string, std::vector<int>> group_of;
  for (const Mesh& m : meshes) {
    if (!m.registered) continue;
    pb::Model model;
    const grpc::Status status = client.GetModel(m.name, &model);
    if (!status.ok() || model.recognition_views() != "ready") {
      std::fprintf(
          stderr, "confidence_eval: model %s is not ready: %s\n", m.name.c_str(),
          status.ok() ? model.recognition_views().c_str() : status.error_message().c_str());
      return 1;
    }
    std::vector<Eigen::Vector3d> ups;
    for (const pb::StablePose& p : model.stable_poses())
      ups.emplace_back(p.up().x(), p.up().y(), p.up().z());
    // Poses whose ups lie within 20 degrees of each other, linked through others, are one
    // (the rule of GroupStablePoses): a lying can's many poses about its axis look the same.
    std::vector<int> groups(ups.size());
    for (size_t k = 0; k < ups.size(); ++k) groups[k] = static_cast<int>(k);
    std::function<int(int)> root = [&](int k) {
      return groups[k] == k ? k : groups[k] = root(groups[k]);
    };
    const double linked = std::cos(20 * M_PI / 180);
    for (size_t a = 0; a < ups.size(); ++a) {
      for (size_t b = a + 1; b < ups.size(); ++b) {
        if (ups[a].dot(ups[b]) >= linked)
          groups[root(static_cast<int>(a))] = root(static_cast<int>(b));
      }
    }
    for (size_t k = 0; k < ups.size(); ++k) groups[k] = root(static_cast<int>(k));
    server_ups[m.name] = std::move(ups);
    group_of[m.name] = std::move(groups);
  }
  std::vector<afford::SceneModel> scene_models;
  for (const Mesh& m : meshes) scene_models.push_back({&m.mesh, &m.poses});

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  for (int s = 0; s < scenes; ++s) {
    const int count = 3 + static_cast<int>(uniform(rng) * 3);  // 3..5 objects
    const auto placed = afford::RandomLayout(scene_models, count, 0.0, seed * 1000 + s);
    afford::SceneOptions options;
    options.seed = seed * 1000 + s;
    options.camera_distance_m = 0.7 + 0.6 * uniform(rng);
    options.camera_elevation_rad = (30 + 40 * uniform(rng)) * M_PI / 180;
    options.camera_azimuth_rad = uniform(rng) * 2 * M_PI;
    options.table_half_size_m = 1.0;
    // Sensors noisier than a Kinect too (a RealSense at the same distance is 1.5-2.5 times).
    const double noisier = 1 + 1.5 * uniform(rng);
    options.noise.axial_sigma_at_1m *= noisier;
    options.noise.quantisation_at_1m *= noisier;
    // The objects as made differ from their models by millimetres (a scan, a catalogue mesh):
    // each is rendered from its mesh stretched by up to +-as_made per axis about its support,
    // so that a right answer's residual is not the sensor's noise alone.
    std::vector<afford::TriangleMesh> made_meshes(placed.size());
    std::vector<afford::SceneModel> made_models;
    std::vector<afford::PlacedObject> made_placed = placed;
    for (size_t i = 0; i < placed.size(); ++i) {
      const Mesh& m = meshes[placed[i].model];
      const Eigen::Isometry3d table_from_model =
          m.poses.poses[placed[i].stable_pose.value_or(0)].table_from_model;
      const Eigen::Vector3d stretch(1 + as_made * (2 * uniform(rng) - 1),
                                    1 + as_made * (2 * uniform(rng) - 1),
                                    1 + as_made * (2 * uniform(rng) - 1));
      made_meshes[i] = m.mesh;
      for (Eigen::Vector3d& v : made_meshes[i].vertices)
        v = table_from_model.inverse() * (stretch.cwiseProduct(table_from_model * v)).eval();
      made_models.push_back({&made_meshes[i], &m.poses});
      made_placed[i].model = static_cast<int>(i);
    }
    auto scene = afford::RenderScene(made_models, made_placed, options);
    if (!scene.ok()) continue;
    const afford::CameraModel& camera = options.camera;
    pb::RecognizeRequest request = afford::bench::DepthFrameRequest(
        *afford::EncodeDepthPng(scene->depth_mm, camera.width_px, camera.height_px), camera);
    for (const Mesh& m : meshes)
      if (m.registered) request.mutable_options()->add_models(m.name);
    request.mutable_options()->set_min_confidence(0);  // every answer, judged here
    pb::RecognizeResponse response;
    const grpc::Status status = client.Recognize(request, &response);
    if (!status.ok()) {
      std::fprintf(stderr, "confidence_eval: scene %d: %s\n", s, status.error_message().c_str());
      return 1;
    }
    std::vector<bool> named(placed.size(), false), named_right(placed.size(), false);
    for (const pb::RecognizedObject& o : response.objects()) {
      const Eigen::Isometry3d pose = afford::bench::FromProto(o.camera_from_object());
      const Mesh* model = nullptr;
      for (const Mesh& m : meshes)
        if (m.name == o.model()) model = &m;
      if (model == nullptr) continue;
      const afford::BoundingBox box = afford::ComputeBoundingBox(model->mesh.vertices);
      const Eigen::Vector3d centre = pose * ((box.min + box.max) / 2);
      const Eigen::Vector2d px(camera.fx_px * centre.x() / centre.z() + camera.cx_px,
                               camera.fy_px * centre.y() / centre.z() + camera.cy_px);
      const int truth = ObjectAt(*scene, camera.width_px, camera.height_px, px);
      bool right = false;
      std::string truth_name;
      int truth_pose = -1;  // the server's pose nearest the truth's
      double up_error_deg = -1, add_s_m = -1;
      if (truth >= 0) {
        const Mesh& t = meshes[placed[truth].model];
        truth_name = t.name;
        if (t.name == o.model() && o.has_stable_pose() && placed[truth].stable_pose) {
          // The truth's up in the model frame, matched to the server's nearest pose.
          const Eigen::Vector3d up = t.poses.poses[*placed[truth].stable_pose].up;
          const auto& ups = server_ups[t.name];
          size_t nearest = 0;
          for (size_t k = 0; k < ups.size(); ++k)
            if (ups[k].dot(up) > ups[nearest].dot(up)) nearest = k;
          truth_pose = static_cast<int>(nearest);
          if (static_cast<size_t>(o.stable_pose()) < ups.size()) {
            up_error_deg =
                std::acos(std::clamp(ups[o.stable_pose()].dot(up), -1.0, 1.0)) * 180 / M_PI;
          }
          const auto& groups = group_of[t.name];
          right = static_cast<size_t>(o.stable_pose()) < groups.size() &&
                  (static_cast<size_t>(o.stable_pose()) == nearest ||
                   groups[o.stable_pose()] == groups[nearest]);
          // Or the surface is where the object's is, up to its symmetry (a bottle lying on its
          // front or its back): the standard ADD-S criterion, 10% of the diameter.
          add_s_m = afford::AddS(t.samples, pose, scene->camera_from_object[truth]);
          right = right || add_s_m < 0.1 * t.diameter_m;
        }
        if (o.confidence() >= kMinConfidence) {
          named[truth] = true;
          if (right) named_right[truth] = true;
        }
      }
      json line = {{"kind", "answer"},
                   {"world", world_label},
                   {"seed", seed},
                   {"scene", s},
                   {"model", o.model()},
                   {"truth", truth_name.empty() ? json() : json(truth_name)},
                   {"right", right},
                   {"stable_pose", o.has_stable_pose() ? json(o.stable_pose()) : json()},
                   {"truth_pose", truth_pose},
                   {"up_error_deg", up_error_deg},
                   {"add_s_m", add_s_m},
                   {"confidence", o.confidence()},
                   {"model_support", o.model_support()},
                   {"cluster_explained", o.cluster_explained()},
                   {"score_margin", o.evidence().score_margin()},
                   {"rmse_to_noise", o.evidence().rmse_to_noise()},
                   {"extents_mismatch", o.evidence().extents_mismatch()},
                   {"fitted_scale", o.fitted_scale()}};
      std::printf("%s\n", line.dump().c_str());
    }
    for (size_t i = 0; i < placed.size(); ++i) {
      const Mesh& m = meshes[placed[i].model];
      if (scene->visible_pixels[i] < 800) continue;  // mostly hidden or outside the picture
      json line = {{"kind", m.registered ? "registered" : "distractor"},
                   {"world", world_label},
                   {"seed", seed},
                   {"scene", s},
                   {"object", m.name},
                   {"named", static_cast<bool>(named[i])},
                   {"named_right", static_cast<bool>(named_right[i])}};
      std::printf("%s\n", line.dump().c_str());
    }
    std::fprintf(stderr, "\rconfidence_eval: world %s, scene %d of %d", world.c_str(), s + 1,
                 scenes);
  }
  std::fprintf(stderr, "\n");
  return 0;
}

std::vector<json> ReadLines(const std::string& path) {
  std::vector<json> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] == '{') out.push_back(json::parse(line));
  }
  return out;
}

afford::ConfidenceSample SampleOf(const json& j) {
  afford::ConfidenceSample s;
  s.features.model_support = j["model_support"];
  s.features.cluster_explained = j["cluster_explained"];
  s.features.score_margin = j["score_margin"];
  s.features.rmse_to_noise = j["rmse_to_noise"];
  s.features.extents_mismatch = j["extents_mismatch"];
  s.right = j["right"];
  return s;
}

int Fit(const std::string& path, const std::string& world) {
  std::vector<afford::ConfidenceSample> samples;
  for (const json& j : ReadLines(path))
    if (j["kind"] == "answer" && (world == "all" || j["world"] == world))
      samples.push_back(SampleOf(j));
  const afford::ConfidenceModel model = afford::FitConfidenceModel(samples);
  std::printf("fitted on world %s, %zu answers:\n    m.bias = %.4f;\n    m.weights = {",
              world.c_str(), samples.size(), model.bias);
  for (int i = 0; i < afford::kConfidenceTerms; ++i)
    std::printf("%s%.4f", i ? ", " : "", model.weights[i]);
  std::printf("};\n");
  return 0;
}

// A reliability diagram: per bin, the share right against the mean confidence, one colour
// per world, with the diagonal of perfect calibration.
void DrawReliability(const std::map<std::string, afford::Calibration>& worlds,
                     const std::string& path) {
  const int size = 480, margin = 60;
  cv::Mat img(size + 2 * margin, size + 2 * margin, CV_8UC3, cv::Scalar(255, 255, 255));
  auto at = [&](double x, double y) {
    return cv::Point(margin + static_cast<int>(x * size),
                     margin + size - static_cast<int>(y * size));
  };
  for (int i = 0; i <= 10; ++i) {
    cv::line(img, at(i / 10.0, 0), at(i / 10.0, 1), cv::Scalar(230, 230, 230), 1);
    cv::line(img, at(0, i / 10.0), at(1, i / 10.0), cv::Scalar(230, 230, 230), 1);
  }
  cv::rectangle(img, at(0, 1), at(1, 0), cv::Scalar(0, 0, 0), 1);
  cv::line(img, at(0, 0), at(1, 1), cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
  // Told apart by colour (BGR), up to seven; "both" in black.
  const cv::Scalar colours[] = {cv::Scalar(200, 90, 30),  cv::Scalar(30, 110, 220),
                                cv::Scalar(60, 160, 40),  cv::Scalar(150, 60, 170),
                                cv::Scalar(20, 180, 220), cv::Scalar(120, 120, 0),
                                cv::Scalar(90, 90, 200)};
  constexpr int kColours = static_cast<int>(sizeof(colours) / sizeof(colours[0]));
  // The legend in the lower right, below the diagonal, on white.
  const int legend_lines = static_cast<int>(worlds.size());
  const cv::Point legend(margin + size / 4, margin + size - 12 - 22 * legend_lines);
  cv::rectangle(img, legend + cv::Point(-6, -6), cv::Point(margin + size - 4, margin + size - 4),
                cv::Scalar(255, 255, 255), cv::FILLED);
  for (int t = 0; t <= 10; t += 5) {
    char tick[8];
    std::snprintf(tick, sizeof(tick), "%.1f", t / 10.0);
    cv::putText(img, tick, at(t / 10.0, 0) + cv::Point(-12, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, tick, at(0, t / 10.0) + cv::Point(-34, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  int w = 0;
  for (const auto& [world, calibration] : worlds) {
    const cv::Scalar colour =
        world == "both" ? cv::Scalar(0, 0, 0) : colours[std::min(w, kColours - 1)];
    cv::Point previous(-1, -1);
    for (const afford::CalibrationBin& bin : calibration.bins) {
      if (bin.count == 0) continue;
      const cv::Point p = at(bin.mean_confidence, bin.share_right);
      cv::circle(img, p, 3 + static_cast<int>(std::sqrt(bin.count)), colour, 2, cv::LINE_AA);
      if (previous.x >= 0) cv::line(img, previous, p, colour, 1, cv::LINE_AA);
      previous = p;
    }
    char text[96];
    int answers = 0;
    for (const afford::CalibrationBin& bin : calibration.bins) answers += bin.count;
    std::snprintf(text, sizeof(text), "%s%s: ECE %.3f, %d answers", world == "both" ? "" : "world ",
                  world.c_str(), calibration.expected_error, answers);
    cv::putText(img, text, legend + cv::Point(0, 14 + 22 * w), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                colour, 1, cv::LINE_AA);
    ++w;
  }
  cv::putText(img, "confidence", cv::Point(margin + size / 2 - 45, margin + size + 40),
              cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "share right", cv::Point(5, margin - 15), cv::FONT_HERSHEY_SIMPLEX, 0.55,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::imwrite(path, img);
}

// `fit_on`: the confidences recomputed from the evidence with a model fitted on that world's
// answers (empty: the server's, as answered).
int Report(const std::string& path, const std::string& png, const std::string& fit_on) {
  std::vector<json> lines = ReadLines(path);
  if (!fit_on.empty()) {
    std::vector<afford::ConfidenceSample> samples;
    for (const json& j : lines)
      if (j["kind"] == "answer" && (fit_on == "all" || j["world"] == fit_on))
        samples.push_back(SampleOf(j));
    const afford::ConfidenceModel model = afford::FitConfidenceModel(samples);
    for (json& j : lines) {
      if (j["kind"] != "answer") continue;
      j["confidence"] = afford::Confidence(model, SampleOf(j).features);
    }
    // Which objects a confident answer names changes with the model.
    std::map<std::tuple<std::string, int, int, std::string>, std::pair<bool, bool>> by_object;
    for (const json& j : lines) {
      if (j["kind"] != "answer" || j["truth"].is_null() || j["confidence"] < kMinConfidence)
        continue;
      auto& [any, right] = by_object[{j["world"], j["seed"], j["scene"], j["truth"]}];
      any = true;
      right = right || j["right"].get<bool>();
    }
    for (json& j : lines) {
      if (j["kind"] == "answer") continue;
      const auto it = by_object.find({j["world"], j["seed"], j["scene"], j["object"]});
      j["named"] = it != by_object.end() && it->second.first;
      j["named_right"] = it != by_object.end() && it->second.second;
    }
  }
  std::map<std::string, std::vector<double>> confidences;
  std::map<std::string, std::vector<bool>> rights;
  struct Counts {
    int answers = 0, right = 0, named = 0, named_right = 0;
    int registered = 0, registered_named = 0, distractors = 0, distractors_unknown = 0;
  };
  std::map<std::string, Counts> counts;
  for (const json& j : lines) {
    const std::string world = j["world"];
    Counts& c = counts[world];
    if (j["kind"] == "answer") {
      const double confidence = j["confidence"];
      const bool right = j["right"];
      confidences[world].push_back(confidence);
      rights[world].push_back(right);
      ++c.answers;
      c.right += right;
      if (confidence >= kMinConfidence) {
        ++c.named;
        c.named_right += right;
      }
    } else if (j["kind"] == "registered") {
      ++c.registered;
      c.registered_named += j["named_right"].get<bool>();
    } else {
      ++c.distractors;
      c.distractors_unknown += !j["named"].get<bool>();
    }
  }
  std::map<std::string, afford::Calibration> calibrations;
  std::printf(
      "| world | answers | right | ECE | named (confidence >= 0.5) | precision | registered "
      "objects named right | distractors left unknown |\n|---|---|---|---|---|---|---|---|\n");
  for (const auto& [world, c] : counts) {
    calibrations[world] = afford::MeasureCalibration(confidences[world], rights[world]);
    std::printf("| %s | %d | %d | %.3f | %d | %.3f | %d of %d (%.3f) | %d of %d (%.3f) |\n",
                world.c_str(), c.answers, c.right, calibrations[world].expected_error, c.named,
                c.named ? static_cast<double>(c.named_right) / c.named : 0.0, c.registered_named,
                c.registered,
                c.registered ? static_cast<double>(c.registered_named) / c.registered : 0.0,
                c.distractors_unknown, c.distractors,
                c.distractors ? static_cast<double>(c.distractors_unknown) / c.distractors : 0.0);
  }
  std::vector<double> all_confidences;
  std::vector<bool> all_rights;
  for (const auto& [world, c] : confidences) {
    all_confidences.insert(all_confidences.end(), c.begin(), c.end());
    all_rights.insert(all_rights.end(), rights[world].begin(), rights[world].end());
  }
  calibrations["both"] = afford::MeasureCalibration(all_confidences, all_rights);
  std::printf("\nboth worlds: %zu answers, ECE %.3f\n", all_confidences.size(),
              calibrations["both"].expected_error);
  if (!png.empty()) DrawReliability(calibrations, png);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: confidence_eval manifest|run|fit|report ... (see the source)\n");
    return 2;
  }
  const std::string command = argv[1];
  std::vector<std::string> positional;
  std::map<std::string, std::string> flags;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && i + 1 < argc) {
      flags[a.substr(2)] = argv[++i];
    } else {
      positional.push_back(a);
    }
  }
  if (command == "manifest" && positional.size() == 2)
    return WriteManifest(positional[0], positional[1]);
  if (command == "run") return Run(flags);
  if (command == "fit" && positional.size() == 1)
    return Fit(positional[0], flags.count("world") ? flags["world"] : "a");
  if (command == "report" && positional.size() == 1)
    return Report(positional[0], flags.count("png") ? flags["png"] : "",
                  flags.count("fit-on") ? flags["fit-on"] : "");
  std::fprintf(stderr, "confidence_eval: unknown command or arguments\n");
  return 2;
}
