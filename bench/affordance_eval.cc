// Paper 000's Fig. 5 on real meshes: trains affordance classifiers on one set of models and
// tests them on another, for every affordance x descriptor x classifier, and prints the test
// accuracy as a Markdown table (plus a PNG bar chart). Also times descriptors and training.
//
// Models: ../shared/data/meshes/{furniture,ycb} with their manifests; labels:
// ../shared/data/labels/affordances.json, expanded onto each model's stable poses exactly as
// the server does. Split by model, never by pose: within each category, models sorted by
// file name alternate train, test, train, ... (so a one-model category trains only).
//
// Usage: affordance_eval [--data DIR] [--folds K] [--seed S] [--png FILE] [--threads N]
//                        [--timing N] [--classifiers svm,boost,rf] [--descriptors see,...]
// --timing N trains on N models drawn in turn from all labelled ones (copies are separate
// groups), prints the training time and stops: training time against the number of models.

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
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "client/mesh_manifest.h"
#include "core/affordance/affordance_learning.h"
#include "core/affordance/affordances.h"
#include "core/affordance/pose_descriptors.h"
#include "core/stable_poses/model_analysis.h"

namespace fs = std::filesystem;
using afford::Affordance;
using afford::ClassifierKind;
using afford::PoseDescriptor;
using Clock = std::chrono::steady_clock;

namespace {

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

struct LoadedModel {
  std::string key, category;
  int pose_count = 0;  // all stable poses; `poses` holds the selected ones
  std::vector<afford::TrainingExample> poses;
  std::string error;
};

std::vector<afford::LabelRule> RulesOf(const nlohmann::json& value, Affordance affordance) {
  std::vector<afford::LabelRule> rules;
  auto add = [&](const std::string& name) {
    auto rule = afford::ParseLabelRule(name, affordance);
    if (rule.ok()) rules.push_back(*rule);
  };
  if (value.is_array()) {
    for (const auto& v : value) add(v.get<std::string>());
  } else {
    add(value.get<std::string>());
  }
  return rules;
}

LoadedModel Load(const std::string& key, const nlohmann::json& entry, double tolerance_deg,
                 const afford::client::ManifestEntry& manifest, int64_t group) {
  LoadedModel out;
  out.key = key;
  out.category = entry.value("category", "");
  std::ifstream in(manifest.file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  afford::ModelAnalysisOptions options;
  options.import.format = manifest.file.extension().string().substr(1);
  options.import.scale_to_m = manifest.scale_to_m == 0 ? 1 : manifest.scale_to_m;
  auto analysis = afford::AnalyzeModel(bytes.str(), options);
  if (!analysis.ok()) {
    out.error = std::string(analysis.status().message());
    return out;
  }
  const auto up = afford::ParseUpAxis(entry.value("up_axis", manifest.up_axis));
  std::vector<Eigen::Vector3d> ups;
  for (const auto& p : analysis->stable.poses) ups.push_back(p.up);
  std::array<std::vector<afford::PoseLabel>, afford::kAffordanceCount> labels;
  for (Affordance a : afford::kAllAffordances) {
    const auto& value = entry["affordances"][afford::AffordanceName(a)];
    labels[static_cast<int>(a)] =
        afford::ExpandRules({RulesOf(value, a), tolerance_deg, ""}, ups, *up);
  }
  const std::vector<PoseDescriptor> all(afford::kAllPoseDescriptors.begin(),
                                        afford::kAllPoseDescriptors.end());
  std::vector<double> probabilities;
  for (const auto& p : analysis->stable.poses) probabilities.push_back(p.probability);
  out.pose_count = static_cast<int>(probabilities.size());
  for (int i : afford::SelectTrainingPoses(probabilities)) {
    const afford::StablePose& pose = analysis->stable.poses[i];
    auto descriptors =
        afford::ComputePoseDescriptors(analysis->imported.mesh, analysis->mass.center_of_mass,
                                       pose.table_from_model.matrix(), all, {});
    if (!descriptors.ok()) {
      out.error = std::string(descriptors.status().message());
      return out;
    }
    afford::TrainingExample example;
    example.group = group;
    for (size_t d = 0; d < all.size(); ++d) example.features[d] = (*descriptors)[d];
    for (Affordance a : afford::kAllAffordances) {
      example.target[static_cast<int>(a)] =
          afford::TrainingTarget(a, labels[static_cast<int>(a)][i], pose.tipping_angle_rad);
    }
    out.poses.push_back(std::move(example));
  }
  return out;
}

// Grouped bars: one panel per classifier, affordances along x, a bar per descriptor.
void WriteChart(const std::string& path, const std::vector<std::string>& descriptors,
                const std::map<std::string, double>& accuracy,
                const std::vector<ClassifierKind>& classifiers) {
  const int panel_h = 260, width = 1100, left = 60, top = 40;
  cv::Mat img(top + panel_h * static_cast<int>(classifiers.size()) + 40, width, CV_8UC3,
              cv::Scalar(255, 255, 255));
  const std::vector<cv::Scalar> colours = {{180, 119, 31},  {14, 127, 255},  {44, 160, 44},
                                           {40, 39, 214},   {189, 103, 148}, {75, 86, 140},
                                           {127, 127, 127}, {34, 189, 188}};
  cv::putText(img, "Test accuracy per affordance x descriptor (models not trained on)", {left, 25},
              cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  const int group_w = (width - left - 20) / afford::kAffordanceCount;
  const int bar_w = (group_w - 20) / static_cast<int>(descriptors.size());
  for (size_t c = 0; c < classifiers.size(); ++c) {
    const int y0 = top + static_cast<int>(c) * panel_h;
    const int plot_h = panel_h - 60, base = y0 + 10 + plot_h;
    // Accuracy axis from 0.5 to 1.
    for (double t : {0.5, 0.6, 0.7, 0.8, 0.9, 1.0}) {
      const int y = base - static_cast<int>((t - 0.5) / 0.5 * plot_h);
      cv::line(img, {left, y}, {width - 20, y},
               t == 0.9 ? cv::Scalar(0, 0, 200) : cv::Scalar(220, 220, 220), 1);
      char label[16];
      std::snprintf(label, sizeof(label), "%.1f", t);
      cv::putText(img, label, {left - 35, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1,
                  cv::LINE_AA);
    }
    cv::putText(img, std::string(afford::ClassifierKindName(classifiers[c])), {left + 5, y0 + 8},
                cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
    for (int a = 0; a < afford::kAffordanceCount; ++a) {
      const int gx = left + a * group_w + 10;
      for (size_t d = 0; d < descriptors.size(); ++d) {
        const std::string key = afford::AffordanceName(static_cast<Affordance>(a)) + "|" +
                                descriptors[d] + "|" + afford::ClassifierKindName(classifiers[c]);
        auto it = accuracy.find(key);
        if (it == accuracy.end()) continue;
        const double v = std::max(0.5, it->second);
        const int h = static_cast<int>((v - 0.5) / 0.5 * plot_h);
        const int x = gx + static_cast<int>(d) * bar_w;
        cv::rectangle(img, {x, base - h}, {x + bar_w - 2, base}, colours[d % colours.size()],
                      cv::FILLED);
      }
      cv::putText(img, afford::AffordanceName(static_cast<Affordance>(a)), {gx, base + 18},
                  cv::FONT_HERSHEY_SIMPLEX, 0.42, {0, 0, 0}, 1, cv::LINE_AA);
    }
  }
  const int ly = img.rows - 15;
  for (size_t d = 0; d < descriptors.size(); ++d) {
    const int x = left + static_cast<int>(d) * 120;
    cv::rectangle(img, {x, ly - 10}, {x + 14, ly}, colours[d % colours.size()], cv::FILLED);
    cv::putText(img, descriptors[d], {x + 20, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1,
                cv::LINE_AA);
  }
  cv::imwrite(path, img);
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data = "../shared/data";
  std::string png;
  afford::TrainingOptions options;
  options.keep_all_candidates = true;
  int threads = 2, timing_models = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--data") data = argv[i + 1];
    if (flag == "--folds") options.folds = std::atoi(argv[i + 1]);
    if (flag == "--seed") options.seed = std::strtoull(argv[i + 1], nullptr, 10);
    if (flag == "--png") png = argv[i + 1];
    if (flag == "--threads") threads = options.threads = std::max(1, std::atoi(argv[i + 1]));
    if (flag == "--timing") timing_models = std::max(1, std::atoi(argv[i + 1]));
    if (flag == "--classifiers" || flag == "--descriptors") {
      std::stringstream list(argv[i + 1]);
      std::vector<ClassifierKind> kinds;
      std::vector<PoseDescriptor> descriptors;
      for (std::string item; std::getline(list, item, ',');) {
        if (flag == "--classifiers")
          kinds.push_back(*afford::ParseClassifierKind(item));
        else
          descriptors.push_back(*afford::ParsePoseDescriptor(item));
      }
      if (flag == "--classifiers")
        options.classifiers = kinds;
      else
        options.descriptors = descriptors;
    }
  }
  std::ifstream label_file(data / "labels" / "affordances.json");
  if (!label_file) {
    std::fprintf(stderr, "no labels under %s (give --data)\n", data.c_str());
    return 2;
  }
  const nlohmann::json labels = nlohmann::json::parse(label_file);
  const double tolerance = labels.value("tolerance_deg", 25.0);

  std::map<std::string, afford::client::ManifestEntry> manifest;  // by label key
  for (const char* folder : {"furniture", "ycb"}) {
    std::vector<afford::client::ManifestEntry> entries;
    std::string error;
    if (!afford::client::ReadMeshManifest(data / "meshes" / folder / "manifest.csv", entries,
                                          error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 2;
    }
    for (const auto& e : entries) {
      manifest[std::string(folder) + "/" +
               fs::relative(e.file, data / "meshes" / folder).string()] = e;
    }
  }
  std::vector<std::string> keys;
  for (const auto& [key, entry] : labels["models"].items()) {
    if (manifest.count(key))
      keys.push_back(key);
    else
      std::fprintf(stderr, "label entry %s has no mesh in the manifests; skipped\n", key.c_str());
  }
  std::sort(keys.begin(), keys.end());

  // Descriptors, on `threads` workers.
  const auto t0 = Clock::now();
  std::vector<LoadedModel> models(keys.size());
  std::atomic<size_t> next{0};
  std::mutex print;
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t) {
    workers.emplace_back([&] {
      for (size_t i; (i = next++) < keys.size();) {
        models[i] = Load(keys[i], labels["models"][keys[i]], tolerance, manifest[keys[i]],
                         static_cast<int64_t>(i));
        std::lock_guard<std::mutex> lock(print);
        std::fprintf(stderr, "\rdescriptors [%zu/%zu] %-60.60s", i + 1, keys.size(),
                     keys[i].c_str());
      }
    });
  }
  for (auto& w : workers) w.join();
  const auto t1 = Clock::now();
  std::fprintf(stderr, "\n");

  // Split by model: alternate within each category.
  std::map<std::string, int> seen_in_category;
  std::vector<afford::TrainingExample> train, test;
  int train_models = 0, test_models = 0, poses = 0;
  for (const LoadedModel& m : models) {
    if (!m.error.empty()) {
      std::fprintf(stderr, "%s: %s; skipped\n", m.key.c_str(), m.error.c_str());
      continue;
    }
    poses += m.pose_count;
    const bool to_train = seen_in_category[m.category]++ % 2 == 0;
    (to_train ? train_models : test_models) += 1;
    for (const auto& p : m.poses) (to_train ? train : test).push_back(p);
  }
  std::printf(
      "models: %d train (%zu poses), %d test (%zu poses), selected from %d stable "
      "poses; descriptors %.1f s on %d threads\n\n",
      train_models, train.size(), test_models, test.size(), poses, Seconds(t0, t1), threads);

  if (timing_models > 0) {
    std::vector<const LoadedModel*> usable;
    for (const LoadedModel& m : models) {
      if (m.error.empty()) usable.push_back(&m);
    }
    std::vector<afford::TrainingExample> set;
    for (int i = 0; i < timing_models; ++i) {
      for (afford::TrainingExample e : usable[i % usable.size()]->poses) {
        e.group = i;
        set.push_back(std::move(e));
      }
    }
    options.keep_all_candidates = false;
    const auto start = Clock::now();
    auto trained = afford::TrainClassifiers(set, options);
    if (!trained.ok()) return 1;
    std::printf("| %d | %zu | %zu | %.1f |\n", timing_models, set.size(),
                trained->candidates.size(), Seconds(start, Clock::now()));
    return 0;
  }
  int non_finite = 0;
  for (const auto* set : {&train, &test}) {
    for (const auto& e : *set) {
      for (const auto& f : e.features) {
        for (float v : f) non_finite += !std::isfinite(v);
      }
    }
  }
  if (non_finite > 0) std::printf("warning: %d non-finite descriptor values\n", non_finite);
  const auto t2 = Clock::now();
  auto result = afford::TrainClassifiers(train, options, [](double f, const std::string& stage) {
    std::fprintf(stderr, "\rtraining %3d%% %-50.50s", static_cast<int>(100 * f), stage.c_str());
  });
  const auto t3 = Clock::now();
  std::fprintf(stderr, "\n");
  if (!result.ok()) {
    std::fprintf(stderr, "training failed: %s\n", std::string(result.status().message()).c_str());
    return 1;
  }
  std::printf("training: %.1f s (%zu candidates, %d-fold CV)\n\n", Seconds(t2, t3),
              result->candidates.size(), options.folds);

  // Test accuracy of every candidate.
  std::map<std::string, double> accuracy;
  std::map<int, std::string> selected_line;
  std::vector<std::string> descriptor_names;
  for (size_t i = 0; i < result->candidates.size(); ++i) {
    const afford::CandidateMetrics& m = result->candidates[i];
    if (std::find(descriptor_names.begin(), descriptor_names.end(), m.descriptor) ==
        descriptor_names.end()) {
      descriptor_names.push_back(m.descriptor);
    }
    int correct = 0, total = 0, positives = 0, true_positives = 0, true_negatives = 0;
    for (const auto& e : test) {
      const auto& target = e.target[static_cast<int>(m.affordance)];
      if (!target.has_value()) continue;
      if (result->fitted[i] == nullptr) continue;
      auto p = afford::PredictWith(*result->fitted[i], e.features);
      if (!p.ok()) continue;
      correct += (*p >= 0.5) == *target;
      positives += *target;
      true_positives += *target && *p >= 0.5;
      true_negatives += !*target && *p < 0.5;
      ++total;
    }
    const double acc = total ? static_cast<double>(correct) / total : 0;
    accuracy[afford::AffordanceName(m.affordance) + "|" + m.descriptor + "|" +
             afford::ClassifierKindName(m.classifier)] = acc;
    if (m.selected) {
      const double tpr = positives ? static_cast<double>(true_positives) / positives : 1;
      const double tnr =
          total > positives ? static_cast<double>(true_negatives) / (total - positives) : 1;
      char line[256];
      std::snprintf(line, sizeof(line), "| %s | %s + %s | %.3f | %.3f | %.3f | %d / %d |",
                    afford::AffordanceName(m.affordance).c_str(), m.descriptor.c_str(),
                    afford::ClassifierKindName(m.classifier).c_str(), m.cv_accuracy, acc,
                    (tpr + tnr) / 2, positives, total);
      selected_line[static_cast<int>(m.affordance)] = line;
    }
  }
  for (ClassifierKind kind : options.classifiers) {
    std::printf("**%s** (test accuracy)\n\n| descriptor |",
                afford::ClassifierKindName(kind).c_str());
    for (Affordance a : afford::kAllAffordances)
      std::printf(" %s |", afford::AffordanceName(a).c_str());
    std::printf("\n|---|");
    for (int a = 0; a < afford::kAffordanceCount; ++a) std::printf("---|");
    std::printf("\n");
    for (const std::string& d : descriptor_names) {
      std::printf("| %s |", d.c_str());
      for (Affordance a : afford::kAllAffordances) {
        auto it = accuracy.find(afford::AffordanceName(a) + "|" + d + "|" +
                                afford::ClassifierKindName(kind));
        if (it == accuracy.end())
          std::printf(" - |");
        else
          std::printf(" %.3f |", it->second);
      }
      std::printf("\n");
    }
    std::printf("\n");
  }
  std::printf(
      "**Selected by cross-validation on the training models** (what the service serves)\n\n");
  std::printf(
      "| affordance | descriptor + classifier | CV accuracy | test accuracy | test balanced "
      "accuracy | test positives / poses |\n|---|---|---|---|---|---|\n");
  for (const auto& [a, line] : selected_line) std::printf("%s\n", line.c_str());
  if (!png.empty()) {
    WriteChart(png, descriptor_names, accuracy, options.classifiers);
    std::printf("\nchart: %s\n", png.c_str());
  }
  return 0;
}
