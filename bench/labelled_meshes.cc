#include "bench/labelled_meshes.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "client/mesh_manifest.h"
#include "core/affordance/computed_evidence.h"
#include "core/geometry/mesh_io.h"
#include "core/stable_poses/model_analysis.h"
#include "sim/procedural_families.h"

namespace afford::bench {
namespace {

namespace fs = std::filesystem;

std::vector<LabelRule> RulesOf(const nlohmann::json& value, Affordance affordance) {
  std::vector<LabelRule> rules;
  auto add = [&](const std::string& name) {
    auto rule = ParseLabelRule(name, affordance);
    if (rule.ok()) rules.push_back(*rule);
  };
  if (value.is_array()) {
    for (const auto& v : value) add(v.get<std::string>());
  } else {
    add(value.get<std::string>());
  }
  return rules;
}

// Analyses a mesh file's bytes and describes its training poses, labelled by `rules` (core
// order) against the model's `up`.
LabelledMesh Describe(const std::string& key, const std::string& category,
                      const std::string& source, const std::string& bytes,
                      const std::string& format, double scale_to_m, const Eigen::Vector3d& up,
                      const std::array<std::vector<LabelRule>, kAffordanceCount>& rules,
                      double tolerance_deg, const std::vector<PoseDescriptor>& descriptors,
                      int64_t group) {
  LabelledMesh out;
  out.key = key;
  out.category = category;
  out.source = source;
  ModelAnalysisOptions options;
  options.import.format = format;
  options.import.scale_to_m = scale_to_m;
  auto analysis = AnalyzeModel(bytes, options);
  if (!analysis.ok()) {
    out.error = std::string(analysis.status().message());
    return out;
  }
  const TriangleMesh& mesh = analysis->imported.mesh;
  out.faces = static_cast<int>(mesh.faces.size());
  std::vector<Eigen::Vector3d> ups;
  for (const auto& p : analysis->stable.poses) ups.push_back(p.up);
  std::array<std::vector<PoseLabel>, kAffordanceCount> labels;
  for (Affordance a : kAllAffordances) {
    const int ai = static_cast<int>(a);
    labels[ai] = ExpandRules({rules[ai], tolerance_deg, ""}, ups, up);
  }
  std::vector<double> probabilities;
  for (const auto& p : analysis->stable.poses) probabilities.push_back(p.probability);
  out.pose_count = static_cast<int>(probabilities.size());
  const std::vector<int> selected = SelectTrainingPoses(probabilities);
  double covered = 0;
  for (int i : selected) covered += probabilities[i];
  PoseDescriptorOptions descriptor_options;
  descriptor_options.canonical_up = up;  // as the service takes the model's up axis
  for (int i : selected) {
    const StablePose& pose = analysis->stable.poses[i];
    auto values =
        ComputePoseDescriptors(mesh, analysis->mass.center_of_mass, pose.table_from_model.matrix(),
                               descriptors, descriptor_options);
    if (!values.ok()) {
      out.error = std::string(values.status().message());
      return out;
    }
    TrainingExample example;
    example.group = group;
    for (size_t d = 0; d < descriptors.size(); ++d) {
      example.features[static_cast<int>(descriptors[d])] = (*values)[d];
    }
    for (Affordance a : kAllAffordances) {
      example.target[static_cast<int>(a)] =
          TrainingTarget(a, labels[static_cast<int>(a)][i], pose.tipping_angle_rad);
    }
    out.poses.push_back(std::move(example));
    out.pose_index.push_back(i);
    out.weight.push_back(covered > 0 ? probabilities[i] / covered : 1.0 / selected.size());
  }
  out.mesh = std::make_shared<const TriangleMesh>(mesh);
  out.stable = std::make_shared<const StablePoseResult>(analysis->stable);
  // What registration pays: evidence in every stable pose.
  const auto start = std::chrono::steady_clock::now();
  (void)ComputeModelEvidence(mesh, analysis->mass.center_of_mass,
                             ModelPosesOf(analysis->stable.poses), {});
  out.evidence_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

LabelledMesh Load(const std::string& key, const nlohmann::json& entry, double tolerance_deg,
                  const client::ManifestEntry& manifest, const std::string& source,
                  const std::vector<PoseDescriptor>& descriptors, int64_t group) {
  std::ifstream in(manifest.file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  std::array<std::vector<LabelRule>, kAffordanceCount> rules;
  for (Affordance a : kAllAffordances) {
    rules[static_cast<int>(a)] = RulesOf(entry["affordances"][AffordanceName(a)], a);
  }
  const auto up = ParseUpAxis(entry.value("up_axis", manifest.up_axis));
  return Describe(key, entry.value("category", ""), source, bytes.str(),
                  manifest.file.extension().string().substr(1),
                  manifest.scale_to_m == 0 ? 1 : manifest.scale_to_m,
                  up.ok() ? *up : Eigen::Vector3d::UnitZ(), rules, tolerance_deg, descriptors,
                  group);
}

// Runs `describe(i)` for i in [0, n) on `threads` workers, with progress on stderr.
std::vector<LabelledMesh> OnWorkers(size_t n, int threads, const char* what,
                                    const std::function<LabelledMesh(size_t)>& describe) {
  std::vector<LabelledMesh> models(n);
  std::atomic<size_t> next{0};
  std::atomic<int> done{0};
  std::mutex print;
  std::vector<std::thread> workers;
  for (int t = 0; t < std::max(1, threads); ++t) {
    workers.emplace_back([&] {
      for (size_t i; (i = next++) < n;) {
        models[i] = describe(i);
        std::lock_guard<std::mutex> lock(print);
        std::fprintf(stderr, "\r%s [%d/%zu] %-60.60s", what, ++done, n, models[i].key.c_str());
      }
    });
  }
  for (auto& w : workers) w.join();
  std::fprintf(stderr, "\n");
  return models;
}

}  // namespace

std::vector<LabelledMesh> MakeProceduralMeshes(int per_family, uint64_t seed,
                                               const std::vector<PoseDescriptor>& descriptors,
                                               int threads) {
  std::vector<ProceduralModel> made;
  for (const std::string& family : ProceduralFamilies()) {
    for (ProceduralModel& m : MakeProceduralFamily(family, per_family, seed)) {
      made.push_back(std::move(m));
    }
  }
  return OnWorkers(made.size(), threads, "procedural", [&](size_t i) {
    std::array<std::vector<LabelRule>, kAffordanceCount> rules;
    for (Affordance a : kAllAffordances) {
      for (const std::string& name : made[i].rules[static_cast<int>(a)]) {
        auto rule = ParseLabelRule(name, a);
        if (rule.ok()) rules[static_cast<int>(a)].push_back(*rule);
      }
    }
    return Describe("procedural/" + made[i].name, made[i].category, "procedural",
                    WritePlyBinary(made[i].mesh), "ply", 1, Eigen::Vector3d::UnitZ(), rules, 25,
                    descriptors, 100000 + static_cast<int64_t>(i));
  });
}

std::vector<LabelledMesh> LoadLabelledMeshes(const fs::path& data,
                                             const std::vector<PoseDescriptor>& descriptors,
                                             int threads, std::string* error) {
  std::ifstream label_file(data / "labels" / "affordances.json");
  if (!label_file) {
    *error = "no labels under " + data.string() + " (give --data)";
    return {};
  }
  const nlohmann::json labels = nlohmann::json::parse(label_file);
  const double tolerance = labels.value("tolerance_deg", 25.0);
  std::map<std::string, client::ManifestEntry> manifest;  // by label key
  std::map<std::string, std::string> source;
  for (const char* folder : {"furniture", "ycb"}) {
    std::vector<client::ManifestEntry> entries;
    // A data folder may hold one of the two (a held-out set: bench/catalogue_heldout.py).
    if (!fs::exists(data / "meshes" / folder)) continue;
    if (!client::ReadMeshManifest(data / "meshes" / folder / "manifest.csv", entries, *error)) {
      return {};
    }
    for (const auto& e : entries) {
      const std::string key =
          std::string(folder) + "/" + fs::relative(e.file, data / "meshes" / folder).string();
      manifest[key] = e;
      source[key] = std::string(folder) == "ycb" ? "YCB" : e.creator;
    }
  }
  std::vector<std::string> keys;
  for (const auto& [key, entry] : labels["models"].items()) {
    if (manifest.count(key)) {
      keys.push_back(key);
    } else {
      std::fprintf(stderr, "label entry %s has no mesh in the manifests; skipped\n", key.c_str());
    }
  }
  std::sort(keys.begin(), keys.end());
  return OnWorkers(keys.size(), threads, "descriptors", [&](size_t i) {
    return Load(keys[i], labels["models"][keys[i]], tolerance, manifest[keys[i]], source[keys[i]],
                descriptors, static_cast<int64_t>(i));
  });
}

}  // namespace afford::bench
