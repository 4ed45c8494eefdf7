// The service's view-based recognition against what a user would otherwise pick for 6DoF pose:
// OpenCV's point-pair-feature detector (cv::ppf_match_3d, Drost et al. 2010) with its ICP, on
// the same synthetic Kinect-like frames, in process (no network for either). Same success
// criterion for both: a detection of the right model whose centre is within 2 cm of the truth
// and whose ADD-S is under 1 cm. PPF gets the frame's points with the table removed (by the
// service's own segmentation), which helps it.
//
// Usage: ppf_compare [--frames N] [--objects K] [--scene-step S] [--catalogue M]
// --catalogue M instead times recognition alone against 6, 20 and M models.

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/surface_matching.hpp>
#include <opencv2/surface_matching/ppf_helpers.hpp>

#include "core/mesh_io.h"
#include "core/model_analysis.h"
#include "core/procedural_meshes.h"
#include "core/scene_segmentation.h"
#include "core/surface_sampling.h"
#include "core/synthetic_scene.h"
#include "core/view_recognition.h"

namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a) {
  return std::chrono::duration<double, std::milli>(Clock::now() - a).count();
}

struct Model {
  std::string name;
  afford::TriangleMesh mesh;
  afford::StablePoseResult poses;
  std::vector<Eigen::Vector3d> samples;
  Eigen::Vector3d centre;
  afford::ModelViews views;
  cv::Mat ppf_points;  // N x 6: x y z nx ny nz
  std::unique_ptr<cv::ppf_match_3d::PPF3DDetector> ppf;
};

struct Detection {
  int model;
  Eigen::Isometry3d camera_from_object;
};

double AddS(const Model& m, const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  double sum = 0;
  for (const auto& p : m.samples) {
    double best = 1e9;
    for (const auto& q : m.samples) best = std::min(best, ((a * p) - (b * q)).squaredNorm());
    sum += std::sqrt(best);
  }
  return sum / m.samples.size();
}

// How many of the visible true objects a set of detections finds.
int Found(const std::vector<Model>& models, const std::vector<afford::PlacedObject>& placed,
          const afford::SyntheticScene& scene, const std::vector<Detection>& detections, int* visible) {
  int found = 0;
  for (size_t i = 0; i < placed.size(); ++i) {
    if (scene.visible_pixels[i] < 800) continue;
    ++*visible;
    const Model& m = models[placed[i].model];
    for (const Detection& d : detections) {
      if (d.model != placed[i].model) continue;
      const Eigen::Isometry3d& truth = scene.camera_from_object[i];
      if ((d.camera_from_object * m.centre - truth * m.centre).norm() < 0.02 &&
          AddS(m, d.camera_from_object, truth) < 0.01) {
        ++found;
        break;
      }
    }
  }
  return found;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 10, objects = 4, catalogue = 0;
  // The share of the sampled scene points used as reference points: OpenCV's sample uses
  // 1/40, which its author calls wrong (opencv_contrib#1079, "should be something like 0.5").
  double scene_step = 0.2;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--frames") frames = std::stoi(argv[i + 1]);
    if (flag == "--objects") objects = std::stoi(argv[i + 1]);
    if (flag == "--catalogue") catalogue = std::stoi(argv[i + 1]);
    if (flag == "--scene-step") scene_step = std::stod(argv[i + 1]);
  }
  std::vector<Model> models;
  double views_s = 0, ppf_train_s = 0;
  for (const afford::DemoModel& demo : afford::MakeDemoModels()) {
    if (demo.name == "chair" || demo.name == "stool" || demo.name == "table") continue;
    Model m;
    m.name = demo.name;
    afford::ModelAnalysisOptions options;
    options.import.format = "ply";
    auto analysis = afford::AnalyzeModel(afford::WritePlyBinary(demo.mesh), options);
    if (!analysis.ok()) return 1;
    m.mesh = analysis->imported.mesh;
    m.poses = analysis->stable;
    m.samples = afford::SampleSurface(m.mesh, 300, 5).points;
    const afford::BoundingBox box = afford::ComputeBoundingBox(m.mesh.vertices);
    m.centre = (box.min + box.max) / 2;
    auto start = Clock::now();
    m.views = *afford::RenderModelViews(m.mesh);
    views_s += Ms(start) / 1000;
    if (catalogue > 0) {  // recognition alone: no PPF models
      models.push_back(std::move(m));
      continue;
    }
    start = Clock::now();
    // 600 points: training time grows steeply with the sample (0.4 s at 500, 24 s at 2000).
    const afford::SurfaceSamples dense = afford::SampleSurface(m.mesh, 600, 9);
    m.ppf_points = cv::Mat(static_cast<int>(dense.points.size()), 6, CV_32F);
    for (size_t p = 0; p < dense.points.size(); ++p) {
      for (int c = 0; c < 3; ++c) {
        m.ppf_points.at<float>(static_cast<int>(p), c) = static_cast<float>(dense.points[p][c]);
        m.ppf_points.at<float>(static_cast<int>(p), 3 + c) = static_cast<float>(dense.normals[p][c]);
      }
    }
    m.ppf = std::make_unique<cv::ppf_match_3d::PPF3DDetector>(0.05, 0.05);  // OpenCV's defaults
    m.ppf->trainModel(m.ppf_points);
    ppf_train_s += Ms(start) / 1000;
    models.push_back(std::move(m));
  }
  std::vector<afford::SceneModel> scene_models;
  std::vector<afford::RecognitionModel> recognition_models;
  for (const Model& m : models) {
    scene_models.push_back({&m.mesh, &m.poses});
    afford::RecognitionModel r{&m.views, {}};
    for (const auto& p : m.poses.poses) r.stable_ups.push_back(p.up);
    recognition_models.push_back(r);
  }
  if (catalogue > 0) {
    // How recognition time grows with the catalogue: the six models' views repeated until
    // there are `catalogue` models (matching scans every view; ICP runs stay bounded).
    for (int size : {static_cast<int>(recognition_models.size()), 20, catalogue}) {
      std::vector<afford::RecognitionModel> many;
      for (int i = 0; i < size; ++i) many.push_back(recognition_models[i % recognition_models.size()]);
      double ms = 0;
      for (int f = 0; f < frames; ++f) {
        afford::SceneOptions options;
        options.seed = 900 + f;
        auto scene = afford::RenderScene(scene_models, afford::RandomLayout(scene_models, objects, 0, 900 + f),
                                         options);
        const afford::OrganizedCloud cloud = afford::BackProject(scene->depth, options.camera);
        auto segmentation = afford::SegmentScene(cloud);
        const auto start = Clock::now();
        auto found = afford::RecognizeClusters(cloud, *segmentation, many, {});
        ms += Ms(start);
      }
      std::printf("| %d | %d | %.0f |\n", size, objects, ms / frames);
    }
    return 0;
  }
  double ours_ms = 0, ppf_ms = 0;
  int ours_found = 0, ppf_found = 0, visible = 0;
  for (int f = 0; f < frames; ++f) {
    afford::SceneOptions options;
    options.seed = 900 + f;
    const auto placed = afford::RandomLayout(scene_models, objects, 0, 900 + f);
    auto scene = afford::RenderScene(scene_models, placed, options);
    if (!scene.ok()) return 1;

    auto start = Clock::now();
    const afford::OrganizedCloud cloud = afford::BackProject(scene->depth, options.camera);
    auto segmentation = afford::SegmentScene(cloud);
    if (!segmentation.ok()) return 1;
    const double segment_ms = Ms(start);
    auto hypotheses = afford::RecognizeClusters(cloud, *segmentation, recognition_models, {});
    ours_ms += Ms(start);
    std::vector<Detection> ours;
    for (const auto& h : *hypotheses) ours.push_back({h.model, h.camera_from_object});
    int v = 0;
    ours_found += Found(models, placed, *scene, ours, &v);
    visible += v;

    // PPF on the points off the table (segmentation time counted for it too).
    start = Clock::now();
    std::vector<cv::Point3f> off_table;
    for (size_t p = 0; p < cloud.points.size(); ++p) {
      if (segmentation->labels[p] > 0) {
        off_table.emplace_back(cloud.points[p].x(), cloud.points[p].y(), cloud.points[p].z());
      }
    }
    cv::Mat scene_points(static_cast<int>(off_table.size()), 3, CV_32F, off_table.data());
    cv::Mat scene_with_normals;
    cv::ppf_match_3d::computeNormalsPC3d(scene_points, scene_with_normals, 6, false,
                                         cv::Vec3f(0, 0, 0));
    std::vector<Detection> ppf;
    for (size_t m = 0; m < models.size(); ++m) {
      std::vector<cv::ppf_match_3d::Pose3DPtr> results;
      models[m].ppf->match(scene_with_normals, results, scene_step, 0.05);
      if (results.size() > 3) results.resize(3);
      cv::ppf_match_3d::ICP icp(100, 0.005f, 2.5f, 8);
      icp.registerModelToScene(models[m].ppf_points, scene_with_normals, results);
      for (const auto& r : results) {
        Eigen::Matrix4d pose;
        for (int i = 0; i < 4; ++i) {
          for (int j = 0; j < 4; ++j) pose(i, j) = r->pose(i, j);
        }
        ppf.push_back({static_cast<int>(m), Eigen::Isometry3d(pose)});
      }
    }
    ppf_ms += Ms(start) + segment_ms;
    v = 0;
    ppf_found += Found(models, placed, *scene, ppf, &v);
    std::fprintf(stderr, "frame %d/%d: ours %d found, %.0f ms so far; PPF %d found, %.0f ms so far\n",
                 f + 1, frames, ours_found, ours_ms, ppf_found, ppf_ms);
  }
  std::printf("| method | objects found | ms per frame | model preparation s (6 models) |\n");
  std::printf("|---|---|---|---|\n");
  std::printf("| views + CVFH (this service) | %d / %d (%.2f) | %.0f | %.1f |\n", ours_found, visible,
              static_cast<double>(ours_found) / visible, ours_ms / frames, views_s);
  std::printf("| OpenCV PPF + ICP | %d / %d (%.2f) | %.0f | %.1f |\n", ppf_found, visible,
              static_cast<double>(ppf_found) / visible, ppf_ms / frames, ppf_train_s);
  std::printf("| ratio (PPF / ours) | %.2f | %.1f | |\n",
              ours_found > 0 ? static_cast<double>(ppf_found) / ours_found : 0, ppf_ms / ours_ms);
  return 0;
}
