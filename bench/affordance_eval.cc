// Affordance learning and computed evidence on real meshes (bench/labelled_meshes.h).
//
// --split alternate (default): paper 000's Fig. 5. Split by model, never by pose: within each
//   category, models sorted by file name alternate train, test, train, ... (so a one-model
//   category trains only). Prints the test accuracy of every affordance x descriptor x
//   classifier as Markdown tables (plus a PNG bar chart), and what cross-validation selected.
// --split source | category: every source (the meshes' creators, and YCB) or category is held
//   out in turn, the classifiers trained on the rest (their own cross-validation holding out
//   categories, as the service does), and the held-out models predicted. Prints per
//   affordance the balanced accuracy of the served choice and of the computed evidence alone,
//   each with poses weighted by probability (a model weighs 1) and per pose, and names the
//   meshes missed.
// Every run also prints the computed evidence alone on all models (it learns nothing) and its
// time per mesh against the mesh size.
// --procedural N: N models of each procedural family (sim/procedural_families.h) as a test:
//   the computed evidence alone, and the classifiers trained on the shared models predicting
//   them. --procedural-seed S picks them (default 202, which no rule was tuned on; 101 was
//   looked at while the evidence was developed).
// --procedural-train N: N models of each family (seed 7) join every training set.
// --test-data DIR: the labelled models of another data folder as a test, as the procedural
//   families are (bench/catalogue_heldout.py makes one from meshes nobody tuned on).
//
// Usage: affordance_eval [--data DIR] [--split alternate|source|category] [--folds K]
//                        [--seed S] [--png FILE] [--threads N] [--timing N]
//                        [--classifiers svm,boost,rf] [--descriptors see,...]
//                        [--procedural N] [--procedural-seed S] [--procedural-train N]
//                        [--test-data DIR] [--show TEXT]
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

#include "bench/labelled_meshes.h"
#include "core/affordance/affordance_learning.h"
#include "core/affordance/affordances.h"
#include "core/affordance/pose_descriptors.h"

namespace fs = std::filesystem;
using afford::Affordance;
using afford::ClassifierKind;
using afford::PoseDescriptor;
using Clock = std::chrono::steady_clock;

namespace {

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Balanced accuracy with each pose weighted (a model's poses sum to 1) and per pose.
struct Tally {
  double tp = 0, pos = 0, tn = 0, neg = 0;
  int n_tp = 0, n_pos = 0, n_tn = 0, n_neg = 0;
  void Add(bool truth, bool predicted, double weight) {
    (truth ? pos : neg) += weight;
    (truth ? n_pos : n_neg) += 1;
    if (truth && predicted) {
      tp += weight;
      ++n_tp;
    }
    if (!truth && !predicted) {
      tn += weight;
      ++n_tn;
    }
  }
  double Weighted() const { return ((pos > 0 ? tp / pos : 1) + (neg > 0 ? tn / neg : 1)) / 2; }
  double PerPose() const {
    return ((n_pos > 0 ? static_cast<double>(n_tp) / n_pos : 1) +
            (n_neg > 0 ? static_cast<double>(n_tn) / n_neg : 1)) /
           2;
  }
};

double ComputedProbability(const afford::TrainingExample& e, Affordance a) {
  const auto& evidence = e.features[static_cast<int>(PoseDescriptor::kEvidence)];
  return evidence.empty() ? -1 : evidence[static_cast<int>(a)];
}

// One pose missed, as the runs list them: "+" falsely available, "-" falsely not, model#pose and
// the pose's weight.
std::string MissedPose(const afford::bench::LabelledMesh& m, size_t k, bool predicted) {
  char item[160];
  std::snprintf(item, sizeof(item), " %s%s#%zu(%.2f)", predicted ? "+" : "-", m.key.c_str(), k,
                m.weight[k]);
  return item;
}

// The served answer's misses, per affordance.
void PrintServedMisses(const std::array<std::string, afford::kAffordanceCount>& missed) {
  std::printf("\nServed answer missed (+ false available, - false not available):\n");
  for (Affordance a : afford::kAllAffordances) {
    if (!missed[static_cast<int>(a)].empty())
      std::printf("- %s:%s\n", afford::AffordanceName(a).c_str(),
                  missed[static_cast<int>(a)].c_str());
  }
}

// The computed evidence alone on every model (it is trained on nothing), and its time.
void PrintComputedOnAll(const std::vector<afford::bench::LabelledMesh>& models, const char* title) {
  std::array<Tally, afford::kAffordanceCount> tally;
  std::map<int, std::string> missed;
  for (const auto& m : models) {
    if (!m.error.empty()) continue;
    for (size_t k = 0; k < m.poses.size(); ++k) {
      for (Affordance a : afford::kAllAffordances) {
        const auto& target = m.poses[k].target[static_cast<int>(a)];
        const double p = ComputedProbability(m.poses[k], a);
        // Unstable's label is the tipping angle itself: nothing to score.
        if (!target.has_value() || p < 0 || a == Affordance::kUnstable) continue;
        tally[static_cast<int>(a)].Add(*target, p >= 0.5, m.weight[k]);
        if ((p >= 0.5) != *target) missed[static_cast<int>(a)] += MissedPose(m, k, p >= 0.5);
      }
    }
  }
  std::printf(
      "**Computed evidence alone, %s** (nothing trained; thresholds fixed by physics, "
      "docs/learning.md)\n\n| affordance | balanced accuracy, poses weighted | per pose | "
      "positive / negative poses |\n|---|---|---|---|\n",
      title);
  for (Affordance a : afford::kAllAffordances) {
    const Tally& t = tally[static_cast<int>(a)];
    std::printf("| %s | %.3f | %.3f | %d / %d |\n", afford::AffordanceName(a).c_str(), t.Weighted(),
                t.PerPose(), t.n_pos, t.n_neg);
  }
  std::printf("\nMissed (+ false available, - false not available; model#pose(weight)):\n");
  for (const auto& [a, list] : missed) {
    std::printf("- %s:%s\n", afford::AffordanceName(static_cast<Affordance>(a)).c_str(),
                list.c_str());
  }
  // Time against size: faces binned by powers of two.
  std::map<int, std::vector<const afford::bench::LabelledMesh*>> by_size;
  for (const auto& m : models) {
    if (m.error.empty())
      by_size[static_cast<int>(std::ceil(std::log2(std::max(1, m.faces))))].push_back(&m);
  }
  std::printf(
      "\n**Computed evidence time, every stable pose, one core**\n\n| faces up to | meshes | "
      "poses (median) | seconds (median) | seconds (max) | slowest |\n|---|---|---|---|---|---|\n");
  for (auto& [bin, list] : by_size) {
    std::sort(list.begin(), list.end(),
              [](auto* a, auto* b) { return a->evidence_seconds < b->evidence_seconds; });
    std::vector<int> poses;
    for (auto* m : list) poses.push_back(m->pose_count);
    std::sort(poses.begin(), poses.end());
    std::printf("| %d | %zu | %d | %.2f | %.2f | %s |\n", 1 << bin, list.size(),
                poses[poses.size() / 2], list[list.size() / 2]->evidence_seconds,
                list.back()->evidence_seconds, list.back()->key.c_str());
  }
  std::printf("\n");
}

// --show TEXT: every selected pose of the models whose key contains TEXT, with its labels
// (1 available, 0 not, - none) and the evidence features (EvidenceFeatures order).
void ShowEvidence(const std::vector<afford::bench::LabelledMesh>& models, const std::string& text) {
  for (const auto& m : models) {
    if (m.key.find(text) == std::string::npos) continue;
    std::printf("%s (%s, %s)%s\n", m.key.c_str(), m.category.c_str(), m.source.c_str(),
                m.error.empty() ? "" : (" error: " + m.error).c_str());
    for (size_t k = 0; k < m.poses.size(); ++k) {
      std::string labels;
      for (const auto& t : m.poses[k].target) labels += t ? (*t ? '1' : '0') : '-';
      std::printf("  #%zu w %.2f labels %s evidence", k, m.weight[k], labels.c_str());
      for (float v : m.poses[k].features[static_cast<int>(PoseDescriptor::kEvidence)])
        std::printf(" %.3g", v);
      std::printf("\n");
    }
  }
}

// Holds out each source or category in turn; see the header.
int RunGroupedSplit(const std::vector<afford::bench::LabelledMesh>& models,
                    const std::vector<afford::bench::LabelledMesh>& extra_training,
                    const std::string& split, afford::TrainingOptions options) {
  std::map<std::string, std::vector<size_t>> groups;
  std::map<std::string, int64_t> category_id;
  for (size_t i = 0; i < models.size(); ++i) {
    if (!models[i].error.empty()) continue;
    groups[split == "source" ? models[i].source : models[i].category].push_back(i);
    category_id.emplace(models[i].category, static_cast<int64_t>(category_id.size()));
  }
  for (const auto& m : extra_training) {
    category_id.emplace(m.category, static_cast<int64_t>(category_id.size()));
  }
  std::array<Tally, afford::kAffordanceCount> served, computed;
  std::array<std::map<std::string, int>, afford::kAffordanceCount> served_by;
  std::array<std::string, afford::kAffordanceCount> missed;
  options.keep_all_candidates = false;
  int fold = 0;
  for (const auto& [name, members] : groups) {
    std::vector<afford::TrainingExample> train;
    for (size_t i = 0; i < models.size(); ++i) {
      if (!models[i].error.empty() || std::find(members.begin(), members.end(), i) != members.end())
        continue;
      for (afford::TrainingExample e : models[i].poses) {
        e.group = category_id[models[i].category];
        train.push_back(std::move(e));
      }
    }
    for (const auto& m : extra_training) {  // never the held-out category
      if (!m.error.empty() || (split == "category" && m.category == name)) continue;
      for (afford::TrainingExample e : m.poses) {
        e.group = category_id[m.category];
        train.push_back(std::move(e));
      }
    }
    std::fprintf(stderr, "\rholding out %s %s [%d/%zu]          ", split.c_str(), name.c_str(),
                 ++fold, groups.size());
    auto result = afford::TrainClassifiers(train, options);
    if (!result.ok()) {
      std::fprintf(stderr, "\ntraining without %s failed: %s\n", name.c_str(),
                   std::string(result.status().message()).c_str());
      return 1;
    }
    for (const afford::CandidateMetrics& m : result->classifiers.Selected()) {
      served_by[static_cast<int>(m.affordance)]
               [m.descriptor + "+" + afford::ClassifierKindName(m.classifier)] += 1;
    }
    for (size_t i : members) {
      const auto& m = models[i];
      for (size_t k = 0; k < m.poses.size(); ++k) {
        for (Affordance a : afford::kAllAffordances) {
          const auto& target = m.poses[k].target[static_cast<int>(a)];
          if (!target.has_value()) continue;
          const double c = ComputedProbability(m.poses[k], a);
          if (c >= 0) computed[static_cast<int>(a)].Add(*target, c >= 0.5, m.weight[k]);
          auto p = result->classifiers.PredictAvailable(a, m.poses[k].features);
          if (!p.ok()) continue;
          served[static_cast<int>(a)].Add(*target, *p >= 0.5, m.weight[k]);
          if ((*p >= 0.5) != *target) missed[static_cast<int>(a)] += MissedPose(m, k, *p >= 0.5);
        }
      }
    }
  }
  std::fprintf(stderr, "\n");
  std::printf(
      "**Leave one %s out** (%zu %ss; each held out in turn, trained on the rest%s)\n\n| "
      "affordance | served: balanced accuracy, poses weighted | per pose | computed alone: "
      "weighted | per pose | served by (folds) |\n|---|---|---|---|---|---|\n",
      split.c_str(), groups.size(), split.c_str(),
      extra_training.empty() ? "" : " and the procedural training models");
  for (Affordance a : afford::kAllAffordances) {
    const int ai = static_cast<int>(a);
    std::string by;
    for (const auto& [what, n] : served_by[ai]) by += what + " " + std::to_string(n) + "; ";
    if (a == Affordance::kUnstable) {  // the service answers it by its definition
      std::printf(
          "| unstable | 1.000 (the tipping angle, its definition; a classifier: %.3f) | "
          "1.000 (%.3f) | | | %s |\n",
          served[ai].Weighted(), served[ai].PerPose(), by.c_str());
      continue;
    }
    std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %s |\n", afford::AffordanceName(a).c_str(),
                served[ai].Weighted(), served[ai].PerPose(), computed[ai].Weighted(),
                computed[ai].PerPose(), by.c_str());
  }
  PrintServedMisses(missed);
  return 0;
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

// The meshes that could not be analysed, on stderr.
void ReportSkipped(const std::vector<afford::bench::LabelledMesh>& models) {
  for (const auto& m : models) {
    if (!m.error.empty()) std::fprintf(stderr, "%s: %s; skipped\n", m.key.c_str(), m.error.c_str());
  }
}

// A test set none of the shared models is: the computed evidence alone on it, and the
// classifiers trained on every shared model (and `extra_training`) predicting it. False when
// training fails.
bool PrintHeldOut(const std::vector<afford::bench::LabelledMesh>& test_models,
                  const std::string& title, const std::vector<afford::bench::LabelledMesh>& models,
                  const std::vector<afford::bench::LabelledMesh>& extra_training,
                  afford::TrainingOptions options) {
  PrintComputedOnAll(test_models, title.c_str());
  std::vector<afford::TrainingExample> train;
  std::map<std::string, int64_t> category_id;
  const std::vector<afford::bench::LabelledMesh>* sets[] = {&models, &extra_training};
  for (const auto* set : sets) {
    for (const auto& m : *set) {
      if (!m.error.empty()) continue;
      const int64_t id =
          category_id.emplace(m.category, static_cast<int64_t>(category_id.size())).first->second;
      for (afford::TrainingExample e : m.poses) {
        e.group = id;
        train.push_back(std::move(e));
      }
    }
  }
  options.keep_all_candidates = false;
  auto result = afford::TrainClassifiers(train, options);
  if (!result.ok()) return false;
  std::array<Tally, afford::kAffordanceCount> served;
  std::array<std::string, afford::kAffordanceCount> missed;
  for (const auto& m : test_models) {
    if (!m.error.empty()) continue;
    for (size_t k = 0; k < m.poses.size(); ++k) {
      for (Affordance a : afford::kAllAffordances) {
        const auto& target = m.poses[k].target[static_cast<int>(a)];
        auto p = result->classifiers.PredictAvailable(a, m.poses[k].features);
        if (!target.has_value() || !p.ok()) continue;
        served[static_cast<int>(a)].Add(*target, *p >= 0.5, m.weight[k]);
        if ((*p >= 0.5) != *target && a != Affordance::kUnstable)
          missed[static_cast<int>(a)] += MissedPose(m, k, *p >= 0.5);
      }
    }
  }
  std::printf(
      "**Served, trained on the shared models%s, predicting the %s**\n\n| affordance | "
      "balanced accuracy, poses weighted | per pose | served by |\n|---|---|---|---|\n",
      extra_training.empty() ? "" : " and procedural seed 7", title.c_str());
  for (const afford::CandidateMetrics& c : result->classifiers.Selected()) {
    const Tally& t = served[static_cast<int>(c.affordance)];
    std::printf("| %s | %.3f | %.3f | %s+%s |\n", afford::AffordanceName(c.affordance).c_str(),
                t.Weighted(), t.PerPose(), c.descriptor.c_str(),
                afford::ClassifierKindName(c.classifier).c_str());
  }
  PrintServedMisses(missed);
  std::printf("\n");
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data = "../shared/data", test_data;
  std::string png, split = "alternate", show;
  afford::TrainingOptions options;
  options.keep_all_candidates = true;
  int threads = 2, timing_models = 0, procedural_test = 0, procedural_train = 0;
  uint64_t procedural_seed = 202;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--data") data = argv[i + 1];
    if (flag == "--test-data") test_data = argv[i + 1];
    if (flag == "--folds") options.folds = std::atoi(argv[i + 1]);
    if (flag == "--seed") options.seed = std::strtoull(argv[i + 1], nullptr, 10);
    if (flag == "--png") png = argv[i + 1];
    if (flag == "--split") split = argv[i + 1];
    if (flag == "--show") show = argv[i + 1];
    if (flag == "--procedural") procedural_test = std::max(0, std::atoi(argv[i + 1]));
    if (flag == "--procedural-train") procedural_train = std::max(0, std::atoi(argv[i + 1]));
    if (flag == "--procedural-seed") procedural_seed = std::strtoull(argv[i + 1], nullptr, 10);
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
  // Descriptors (the evidence always: it is scored alone too), on `threads` workers.
  std::vector<PoseDescriptor> wanted = options.descriptors;
  if (std::find(wanted.begin(), wanted.end(), PoseDescriptor::kEvidence) == wanted.end())
    wanted.push_back(PoseDescriptor::kEvidence);
  const auto t0 = Clock::now();
  std::string error;
  const std::vector<afford::bench::LabelledMesh> models =
      afford::bench::LoadLabelledMeshes(data, wanted, threads, &error);
  if (models.empty()) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 2;
  }
  const auto t1 = Clock::now();
  ReportSkipped(models);
  std::printf("descriptors of %zu models: %.1f s on %d threads\n\n", models.size(), Seconds(t0, t1),
              threads);
  if (!show.empty()) {
    ShowEvidence(models, show);
    return 0;
  }
  PrintComputedOnAll(models, "every shared model");
  std::vector<afford::bench::LabelledMesh> extra_training;
  if (procedural_train > 0) {
    extra_training = afford::bench::MakeProceduralMeshes(procedural_train, 7, wanted, threads);
  }
  if (procedural_test > 0) {
    const auto test_models =
        afford::bench::MakeProceduralMeshes(procedural_test, procedural_seed, wanted, threads);
    const std::string title = "procedural families (seed " + std::to_string(procedural_seed) + ")";
    if (!PrintHeldOut(test_models, title, models, extra_training, options)) return 1;
  }
  if (!test_data.empty()) {
    const std::vector<afford::bench::LabelledMesh> test_models =
        afford::bench::LoadLabelledMeshes(test_data, wanted, threads, &error);
    if (test_models.empty()) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 2;
    }
    ReportSkipped(test_models);
    const std::string title = "held-out models of " + test_data.string();
    if (!PrintHeldOut(test_models, title, models, extra_training, options)) return 1;
  }
  if (split == "source" || split == "category")
    return RunGroupedSplit(models, extra_training, split, options);
  if (split != "alternate") {
    std::fprintf(stderr, "--split must be alternate, source or category\n");
    return 2;
  }

  // Split by model: alternate within each category.
  std::map<std::string, int> seen_in_category;
  std::map<std::string, int64_t> category_id;
  std::vector<afford::TrainingExample> train, test;
  int train_models = 0, test_models = 0, poses = 0;
  for (const auto& m : models) {
    if (!m.error.empty()) continue;
    poses += m.pose_count;
    const bool to_train = seen_in_category[m.category]++ % 2 == 0;
    (to_train ? train_models : test_models) += 1;
    for (afford::TrainingExample p : m.poses) {
      p.group = category_id.emplace(m.category, static_cast<int64_t>(category_id.size()))
                    .first->second;  // cross-validation holds out categories, as served
      (to_train ? train : test).push_back(std::move(p));
    }
  }
  std::printf(
      "models: %d train (%zu poses), %d test (%zu poses), selected from %d stable poses\n\n",
      train_models, train.size(), test_models, test.size(), poses);

  if (timing_models > 0) {
    std::vector<const afford::bench::LabelledMesh*> usable;
    for (const auto& m : models) {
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
