#include "bench/labelled_meshes.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "client/mesh_manifest.h"
#include "core/affordance/computed_evidence.h"
#include "core/stable_poses/model_analysis.h"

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

LabelledMesh Load(const std::string& key, const nlohmann::json& entry, double tolerance_deg,
                  const client::ManifestEntry& manifest, const std::string& source,
                  const std::vector<PoseDescriptor>& descriptors, int64_t group) {
  LabelledMesh out;
  out.key = key;
  out.category = entry.value("category", "");
  out.source = source;
  std::ifstream in(manifest.file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  ModelAnalysisOptions options;
  options.import.format = manifest.file.extension().string().substr(1);
  options.import.scale_to_m = manifest.scale_to_m == 0 ? 1 : manifest.scale_to_m;
  auto analysis = AnalyzeModel(bytes.str(), options);
  if (!analysis.ok()) {
    out.error = std::string(analysis.status().message());
    return out;
  }
  const TriangleMesh& mesh = analysis->imported.mesh;
  out.faces = static_cast<int>(mesh.faces.size());
  const auto up = ParseUpAxis(entry.value("up_axis", manifest.up_axis));
  std::vector<Eigen::Vector3d> ups;
  for (const auto& p : analysis->stable.poses) ups.push_back(p.up);
  std::array<std::vector<PoseLabel>, kAffordanceCount> labels;
  for (Affordance a : kAllAffordances) {
    const auto& value = entry["affordances"][AffordanceName(a)];
    labels[static_cast<int>(a)] = ExpandRules({RulesOf(value, a), tolerance_deg, ""}, ups, *up);
  }
  std::vector<double> probabilities;
  for (const auto& p : analysis->stable.poses) probabilities.push_back(p.probability);
  out.pose_count = static_cast<int>(probabilities.size());
  const std::vector<int> selected = SelectTrainingPoses(probabilities);
  double covered = 0;
  for (int i : selected) covered += probabilities[i];
  for (int i : selected) {
    const StablePose& pose = analysis->stable.poses[i];
    auto values = ComputePoseDescriptors(mesh, analysis->mass.center_of_mass,
                                         pose.table_from_model.matrix(), descriptors, {});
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
    out.weight.push_back(covered > 0 ? probabilities[i] / covered : 1.0 / selected.size());
  }
  // What registration pays: evidence in every stable pose.
  const auto start = std::chrono::steady_clock::now();
  ModelPoses all;
  for (const StablePose& pose : analysis->stable.poses) {
    all.ups.push_back(pose.up);
    all.table_from_model.push_back(pose.table_from_model.matrix());
    all.probabilities.push_back(pose.probability);
  }
  (void)ComputeModelEvidence(mesh, analysis->mass.center_of_mass, all, {});
  out.evidence_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace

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
  std::vector<LabelledMesh> models(keys.size());
  std::atomic<size_t> next{0};
  std::atomic<int> done{0};
  std::mutex print;
  std::vector<std::thread> workers;
  for (int t = 0; t < std::max(1, threads); ++t) {
    workers.emplace_back([&] {
      for (size_t i; (i = next++) < keys.size();) {
        models[i] = Load(keys[i], labels["models"][keys[i]], tolerance, manifest[keys[i]],
                         source[keys[i]], descriptors, static_cast<int64_t>(i));
        std::lock_guard<std::mutex> lock(print);
        std::fprintf(stderr, "\rdescriptors [%d/%zu] %-60.60s", ++done, keys.size(),
                     keys[i].c_str());
      }
    });
  }
  for (auto& w : workers) w.join();
  std::fprintf(stderr, "\n");
  return models;
}

}  // namespace afford::bench
