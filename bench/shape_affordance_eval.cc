// Affordances of unknown objects from their observed shape (core/affordance/observed_shape.h):
// every labelled mesh of DATA and the procedural families rendered in its training stable
// poses (those covering 95% of drops, at most 12) from several viewpoints with a Kinect's or a
// RealSense's noise, segmented as the server segments a frame, measured, and judged on what
// the model never saw: fitted without a whole category (or source), predicted on it.
// Prints balanced accuracy (samples weighted by their pose's probability) and expected
// calibration error per affordance; with --write-model FILE, fits on everything and writes the
// served model as C++ (core/affordance/observed_shape_model.cc).
//
//   shape_affordance_eval [--data ../shared/data] [--views 3] [--procedural 6] [--seed 1]
//                         [--threads 2] [--balanced 0|1] [--write-model FILE]

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "bench/labelled_meshes.h"
#include "core/affordance/observed_shape.h"
#include "core/frames/depth_frame.h"
#include "core/recognition/segmentation.h"
#include "sim/synthetic_scene.h"

namespace {

using afford::ObservedShape;
using afford::ShapeSample;
using afford::bench::LabelledMesh;

struct View {
  ShapeSample sample;
  std::string category, source, key;
  int pose = 0;
};

// Renders one view of `mesh` resting in its selected pose `p`; false when the segmentation
// does not give the object as one cluster of at least 100 points.
bool MeasureView(const LabelledMesh& mesh, size_t p, int view, uint64_t seed, View* out) {
  const afford::TriangleMesh& m = *mesh.mesh;
  Eigen::Vector3d lo = m.vertices.front(), hi = m.vertices.front();
  for (const Eigen::Vector3d& v : m.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const double radius = (hi - lo).norm() / 2;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  afford::SceneOptions options;
  options.seed = seed;
  options.camera_elevation_rad = 0.45 + 0.6 * unit(rng);
  options.camera_azimuth_rad = 2 * M_PI * unit(rng);
  options.camera_distance_m = std::max(0.7, 3.2 * radius) * (0.9 + 0.4 * unit(rng));
  options.look_at = Eigen::Vector3d(0, 0, radius * 0.6);
  options.table_half_size_m = std::max(0.6, 4 * radius);
  if (view % 2 == 1) options.noise = afford::RealSenseNoise();
  afford::PlacedObject placed;
  placed.model = 0;
  placed.stable_pose = mesh.pose_index[p];
  placed.yaw_rad = 2 * M_PI * unit(rng);
  auto scene = afford::RenderScene({{mesh.mesh.get(), mesh.stable.get()}}, {placed}, options);
  if (!scene.ok()) return false;
  const afford::OrganizedCloud cloud = afford::BackProject(scene->depth, options.camera);
  auto segmentation = afford::SegmentScene(cloud);
  if (!segmentation.ok()) return false;
  // The cluster that is most the object.
  int best = -1, best_overlap = 0;
  for (size_t c = 0; c < segmentation->clusters.size(); ++c) {
    int overlap = 0;
    for (int pixel : segmentation->clusters[c]) overlap += scene->object_index[pixel] == 0;
    if (overlap > best_overlap) {
      best_overlap = overlap;
      best = static_cast<int>(c);
    }
  }
  if (best < 0 || best_overlap < 100) return false;
  std::vector<Eigen::Vector3f> points;
  for (int pixel : segmentation->clusters[best]) points.push_back(cloud.points[pixel]);
  const afford::TablePlane& support = segmentation->SupportOf(best);
  out->sample.shape = afford::MeasureObservedShape(points, support.normal, support.offset_m);
  for (int a = 0; a < afford::kAffordanceCount; ++a) {
    const auto& target = mesh.poses[p].target[a];
    out->sample.available[a] = target ? (*target ? 1 : 0) : -1;
  }
  out->sample.weight = mesh.weight[p];
  out->category = mesh.category;
  out->source = mesh.source;
  out->key = mesh.key;
  out->pose = mesh.pose_index[p];
  return true;
}

struct Score {
  double tp = 0, fn = 0, tn = 0, fp = 0;
  std::vector<std::pair<double, int>> calibration;  // (probability, truth), weights folded in
  double BalancedAccuracy() const {
    const double tpr = tp + fn > 0 ? tp / (tp + fn) : 1, tnr = tn + fp > 0 ? tn / (tn + fp) : 1;
    return (tpr + tnr) / 2;
  }
};

double Ece(const std::vector<std::pair<double, int>>& predictions) {
  double bins_weight[10] = {}, bins_p[10] = {}, bins_y[10] = {};
  for (const auto& [p, y] : predictions) {
    const int b = std::min(9, static_cast<int>(p * 10));
    bins_weight[b] += 1;
    bins_p[b] += p;
    bins_y[b] += y;
  }
  double ece = 0;
  for (int b = 0; b < 10; ++b) {
    if (bins_weight[b] > 0) ece += std::abs(bins_p[b] - bins_y[b]);
  }
  return predictions.empty() ? 0 : ece / predictions.size();
}

// Held out by `by` ("category" or "source"): each group predicted by a model fitted without it.
std::vector<Score> HoldOut(const std::vector<View>& views, const std::string& by, bool balanced) {
  std::set<std::string> groups;
  for (const View& v : views) groups.insert(by == "source" ? v.source : v.category);
  std::vector<Score> scores(afford::kAffordanceCount);
  for (const std::string& group : groups) {
    std::vector<ShapeSample> train;
    std::vector<const View*> test;
    for (const View& v : views) {
      ((by == "source" ? v.source : v.category) == group ? (test.push_back(&v), 0)
                                                         : (train.push_back(v.sample), 0));
    }
    const afford::ShapeAffordanceModel model =
        afford::FitShapeAffordanceModel(train, 1.0, balanced);
    for (const View* v : test) {
      const auto p = afford::PredictShapeAffordances(model, v->sample.shape);
      for (int a = 0; a < afford::kAffordanceCount; ++a) {
        const int truth = v->sample.available[a];
        if (truth < 0 || p[a] < 0) continue;
        Score& s = scores[a];
        const double w = v->sample.weight;
        if (truth == 1) (p[a] >= 0.5 ? s.tp : s.fn) += w;
        if (truth == 0) (p[a] < 0.5 ? s.tn : s.fp) += w;
        s.calibration.emplace_back(p[a], truth);
      }
    }
  }
  return scores;
}

void WriteModel(const afford::ShapeAffordanceModel& model, const std::string& path,
                size_t samples) {
  std::ofstream out(path);
  auto array = [&](const std::array<double, afford::kShapeFeatureCount>& values) {
    std::string text = "{";
    for (size_t i = 0; i < values.size(); ++i) {
      char number[40];
      std::snprintf(number, sizeof(number), "%s%.9g", i ? ", " : "", values[i]);
      text += number;
    }
    return text + "}";
  };
  out << "// Written by bench/shape_affordance_eval --write-model, then clang-format (do not "
         "edit\n"
         "// by hand): the shape affordance model fitted on every labelled view ("
      << samples
      << " views).\n"
         "#include \"core/affordance/observed_shape.h\"\n\n"
         "namespace afford {\n\n"
         "const ShapeAffordanceModel& DefaultShapeAffordanceModel() {\n"
         "  static const ShapeAffordanceModel kModel = [] {\n"
         "    ShapeAffordanceModel model;\n"
      << "    model.mean = " << array(model.mean) << ";\n"
      << "    model.scale = " << array(model.scale) << ";\n";
  for (int a = 0; a < afford::kAffordanceCount; ++a) {
    const auto& w = model.affordance[a];
    if (!w.trained) continue;
    out << "    model.affordance[" << a << "].w = " << array(w.w) << ";\n"
        << "    model.affordance[" << a << "].bias = " << w.bias << ";\n"
        << "    model.affordance[" << a << "].trained = true;\n";
  }
  out << "    return model;\n  }();\n  return kModel;\n}\n\n}  // namespace afford\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = "../shared/data", write_model;
  int views_per_pose = 3, procedural = 6, threads = 2;
  bool balanced = false;
  uint64_t seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--data")
      data = value;
    else if (flag == "--views")
      views_per_pose = std::stoi(value);
    else if (flag == "--procedural")
      procedural = std::stoi(value);
    else if (flag == "--seed")
      seed = std::stoull(value);
    else if (flag == "--threads")
      threads = std::stoi(value);
    else if (flag == "--write-model")
      write_model = value;
    else if (flag == "--balanced")
      balanced = value == "1";
    else {
      std::fprintf(stderr, "shape_affordance_eval: unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  std::string error;
  std::vector<LabelledMesh> meshes = afford::bench::LoadLabelledMeshes(data, {}, threads, &error);
  if (meshes.empty()) {
    std::fprintf(stderr, "shape_affordance_eval: %s\n", error.c_str());
    return 1;
  }
  if (procedural > 0) {
    std::vector<LabelledMesh> made =
        afford::bench::MakeProceduralMeshes(procedural, seed, {}, threads);
    meshes.insert(meshes.end(), made.begin(), made.end());
  }
  // Every (mesh, pose, view), rendered and measured on `threads` workers.
  std::vector<std::tuple<size_t, size_t, int>> jobs;
  for (size_t m = 0; m < meshes.size(); ++m) {
    if (!meshes[m].error.empty() || !meshes[m].mesh) continue;
    for (size_t p = 0; p < meshes[m].poses.size(); ++p) {
      for (int v = 0; v < views_per_pose; ++v) jobs.emplace_back(m, p, v);
    }
  }
  std::vector<View> views;
  std::mutex mutex;
  size_t next = 0, done = 0, lost = 0;
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t) {
    workers.emplace_back([&] {
      while (true) {
        size_t j;
        {
          std::lock_guard<std::mutex> lock(mutex);
          if (next >= jobs.size()) return;
          j = next++;
        }
        const auto [m, p, v] = jobs[j];
        View view;
        const bool ok = MeasureView(meshes[m], p, v, seed * 1000003 + j, &view);
        std::lock_guard<std::mutex> lock(mutex);
        if (ok) {
          view.sample.weight /= views_per_pose;
          views.push_back(std::move(view));
        } else {
          ++lost;
        }
        if (++done % 50 == 0 || done == jobs.size()) {
          std::fprintf(stderr, "\rviews %zu/%zu (%zu not segmented as one object)", done,
                       jobs.size(), lost);
        }
      }
    });
  }
  for (std::thread& w : workers) w.join();
  std::fprintf(stderr, "\n");
  std::sort(views.begin(), views.end(), [](const View& a, const View& b) {
    return std::tie(a.key, a.pose, a.sample.weight) < std::tie(b.key, b.pose, b.sample.weight);
  });
  std::set<std::string> categories, sources;
  for (const View& v : views) {
    categories.insert(v.category);
    sources.insert(v.source);
  }
  std::printf("%zu views of %zu meshes (%zu categories, %zu sources); %zu not one cluster\n\n",
              views.size(), meshes.size(), categories.size(), sources.size(), lost);
  const std::vector<Score> by_category = HoldOut(views, "category", balanced);
  const std::vector<Score> by_source = HoldOut(views, "source", balanced);
  std::printf(
      "| affordance | leave one category out: balanced accuracy | ECE | leave one source out: "
      "balanced accuracy | ECE | views available / labelled |\n|---|---|---|---|---|---|\n");
  for (afford::Affordance a : afford::kAllAffordances) {
    const int ai = static_cast<int>(a);
    int positive = 0, labelled = 0;
    for (const View& v : views) {
      labelled += v.sample.available[ai] >= 0;
      positive += v.sample.available[ai] == 1;
    }
    std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %d / %d |\n", afford::AffordanceName(a).c_str(),
                by_category[ai].BalancedAccuracy(), Ece(by_category[ai].calibration),
                by_source[ai].BalancedAccuracy(), Ece(by_source[ai].calibration), positive,
                labelled);
  }
  if (!write_model.empty()) {
    std::vector<ShapeSample> all;
    for (const View& v : views) all.push_back(v.sample);
    WriteModel(afford::FitShapeAffordanceModel(all, 1.0, balanced), write_model, all.size());
    std::printf("\nmodel written to %s\n", write_model.c_str());
  }
  return 0;
}
