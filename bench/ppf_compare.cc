// The service's view-based recognition against what a user would otherwise pick for 6DoF pose:
// OpenCV's point-pair-feature detector (cv::ppf_match_3d, Drost et al. 2010) with its ICP, on
// the same frames, in process (no network for either).
// - Synthetic Kinect-like frames of the demo models (default): a detection of the right model
//   whose centre is within 2 cm of the truth and whose ADD-S is under 1 cm finds an object.
// - Real frames (--real DATA_DIR: the five PoseCNN frames with the seven YCB meshes): there are
//   no true poses, so a detection of the right model whose centre projects into the object's
//   box in the colour image (read off by eye, kPoseCnnObjects) and lies within 10 cm of the
//   depth measured there finds it; orientation is not judged.
// PPF gets each cluster of the service's own segmentation and answers its best-voted pose per
// cluster (default), or all points off the table and its best poses per model
// (--per-cluster 0). --ppf 0 runs this service alone.
//
// Usage: ppf_compare [--frames N] [--objects K] [--real DATA_DIR] [--ppf 0|1] [--per-cluster 0|1]
//   [--best-per-cluster 0|1] [--icp-levels L] [--our-icp 0|1] [--scene-step S]
//   [--scene-distance D] [--normal-neighbours K] [--flip-normals 0|1] [--poses P] (PpfSettings)
// --catalogue M instead times recognition alone against 6, 20 and M models.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/surface_matching.hpp>
#include <opencv2/surface_matching/ppf_helpers.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/frames/depth_frame.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/nearest_points.h"
#include "core/geometry/primitives.h"
#include "core/geometry/surface_sampling.h"
#include "core/recognition/frame_recognition.h"
#include "core/recognition/icp.h"
#include "core/recognition/segmentation.h"
#include "core/stable_poses/model_analysis.h"
#include "sim/demo_models.h"
#include "sim/synthetic_scene.h"

namespace {

namespace fs = std::filesystem;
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
  double diameter_m = 0;
};

struct Detection {
  int model;
  Eigen::Isometry3d camera_from_object;
  double votes = 0;  // PPF's score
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
          const afford::SyntheticScene& scene, const std::vector<Detection>& detections,
          int* visible) {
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

struct PpfSettings {
  bool run = true;  // false: this service's pipeline alone
  // The share of the sampled scene points used as reference points: OpenCV's sample uses
  // 1/40, which its author calls wrong (opencv_contrib#1079, "should be something like 0.5").
  double scene_step = 0.2;
  // Scene normals from 12 neighbours, turned towards the camera (the model's point outwards; with
  // OpenCV's sample's 6 unturned ones half the scene's normals point into the objects).
  int normal_neighbours = 12;
  bool flip_normals = true;
  double scene_distance_of_model = 0.05;  // the scene's sampling step, in model diameters
  int icp_levels = 3;  // OpenCV's ICP (its sample: 8, slower, no better); 0: none
  // Refine PPF's poses with this service's ICP instead of OpenCV's: the scene's points near the
  // pose aligned onto the model's sample (tells whether PPF's poses or the ICP limit it).
  bool our_icp = false;
  bool per_cluster = true;  // PPF on each cluster rather than on all points off the table
  // Per cluster, only the pose with the most votes over all models: one answer per cluster, as
  // this service gives at most (PPF has no rejection of its own).
  bool best_per_cluster = true;
  int poses_per_model = 3;
};

std::vector<cv::Point3f> PointsAt(const afford::OrganizedCloud& cloud,
                                  const std::vector<int>& pixels) {
  std::vector<cv::Point3f> out;
  for (const int p : pixels)
    out.emplace_back(cloud.points[p].x(), cloud.points[p].y(), cloud.points[p].z());
  return out;
}

// The scene's points near a pose aligned onto the model's points by this service's ICP (scene
// onto model: every scene point has its match on the model, hidden model parts none).
Eigen::Isometry3d RefineWithOurIcp(const Model& model, const std::vector<cv::Point3f>& scene,
                                   const Eigen::Isometry3d& camera_from_object) {
  const Eigen::Vector3d centre = camera_from_object * model.centre;
  const double reach = model.diameter_m / 2 + 0.02;
  std::vector<Eigen::Vector3f> near;
  for (const cv::Point3f& p : scene) {
    const Eigen::Vector3f q(p.x, p.y, p.z);
    if ((q.cast<double>() - centre).norm() < reach) near.push_back(q);
  }
  if (near.size() < 10) return camera_from_object;
  std::vector<Eigen::Vector3f> model_points;
  for (int i = 0; i < model.ppf_points.rows; ++i) {
    const float* row = model.ppf_points.ptr<float>(i);
    model_points.emplace_back(row[0], row[1], row[2]);
  }
  const afford::NearestPoints target(std::move(model_points));
  afford::IcpOptions options;
  options.iterations = 50;
  const afford::IcpResult aligned = afford::AlignIcp(
      afford::Subsample(near, 1500), target, camera_from_object.inverse().cast<float>(), options);
  return aligned.target_from_source.inverse().cast<double>();
}

// The best poses of every model in a set of points, by PPF voting and then OpenCV's ICP.
std::vector<Detection> PpfDetect(const std::vector<Model>& models, std::vector<cv::Point3f> points,
                                 const PpfSettings& settings) {
  std::vector<Detection> out;
  if (points.size() < 10) return out;
  cv::Mat scene_points(static_cast<int>(points.size()), 3, CV_32F, points.data());
  cv::Mat scene_with_normals;
  cv::ppf_match_3d::computeNormalsPC3d(scene_points, scene_with_normals, settings.normal_neighbours,
                                       settings.flip_normals, cv::Vec3f(0, 0, 0));
  // OpenCV samples the scene on a grid relative to the scene's own extent, not to the model
  // (its forks changed that): the relative step is chosen so that the scene's cells are as
  // large as asked in model diameters.
  Eigen::Vector3f low = Eigen::Vector3f::Constant(1e9f), high = -low;
  for (const cv::Point3f& p : points) {
    low = low.cwiseMin(Eigen::Vector3f(p.x, p.y, p.z));
    high = high.cwiseMax(Eigen::Vector3f(p.x, p.y, p.z));
  }
  const double scene_extent_m = std::max(1e-3f, (high - low).maxCoeff());
  for (size_t m = 0; m < models.size(); ++m) {
    std::vector<cv::ppf_match_3d::Pose3DPtr> results;
    const double scene_distance =
        std::min(1.0, settings.scene_distance_of_model * models[m].diameter_m / scene_extent_m);
    models[m].ppf->match(scene_with_normals, results, settings.scene_step, scene_distance);
    if (results.size() > static_cast<size_t>(settings.poses_per_model))
      results.resize(settings.poses_per_model);
    // OpenCV 4.6 averages the quaternions of a pose cluster without normalising the mean
    // (opencv_contrib#3223, #2553): the rotation it returns is scaled, here by 0.25-0.65, and
    // every pose is off by centimetres, its ICP then diverges. Each pose's rotation is replaced by
    // the nearest rotation before anything uses it.
    for (const auto& r : results) {
      Eigen::Matrix3d rotation;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) rotation(i, j) = r->pose(i, j);
      }
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(rotation,
                                                  Eigen::ComputeFullU | Eigen::ComputeFullV);
      rotation = svd.matrixU() * svd.matrixV().transpose();
      cv::Matx44d fixed = r->pose;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) fixed(i, j) = rotation(i, j);
      }
      r->updatePose(fixed);
    }
    if (settings.icp_levels > 0 && !settings.our_icp) {
      cv::ppf_match_3d::ICP icp(100, 0.005f, 2.5f, settings.icp_levels);
      icp.registerModelToScene(models[m].ppf_points, scene_with_normals, results);
    }
    for (const auto& r : results) {
      Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 4; ++j) camera_from_object.matrix()(i, j) = r->pose(i, j);
      }
      if (settings.our_icp)
        camera_from_object = RefineWithOurIcp(models[m], points, camera_from_object);
      out.push_back({static_cast<int>(m), camera_from_object, static_cast<double>(r->numVotes)});
    }
  }
  return out;
}

// PPF on the points off the table, or on each cluster.
std::vector<Detection> PpfOnFrame(const std::vector<Model>& models,
                                  const afford::OrganizedCloud& cloud,
                                  const afford::SceneSegmentation& segmentation,
                                  const PpfSettings& settings) {
  std::vector<Detection> ppf;
  if (settings.per_cluster) {
    for (const std::vector<int>& cluster : segmentation.clusters) {
      const std::vector<Detection> found = PpfDetect(models, PointsAt(cloud, cluster), settings);
      if (!settings.best_per_cluster) {
        ppf.insert(ppf.end(), found.begin(), found.end());
        continue;
      }
      const auto best = std::max_element(
          found.begin(), found.end(),
          [](const Detection& a, const Detection& b) { return a.votes < b.votes; });
      if (best != found.end()) ppf.push_back(*best);
    }
    return ppf;
  }
  std::vector<int> off_table;
  for (size_t p = 0; p < cloud.points.size(); ++p) {
    if (segmentation.labels[p] > 0) off_table.push_back(static_cast<int>(p));
  }
  return PpfDetect(models, PointsAt(cloud, off_table), settings);
}

// A model's mesh analysed as the service does it, its recognition views rendered and, with
// `with_ppf`, OpenCV's PPF model trained on a surface sample.
absl::StatusOr<Model> PrepareModel(const std::string& name, const std::string& bytes,
                                   const std::string& format, bool with_ppf, double* views_s,
                                   double* ppf_train_s) {
  Model m;
  m.name = name;
  afford::ModelAnalysisOptions options;
  options.import.format = format;
  auto analysis = afford::AnalyzeModel(bytes, options);
  if (!analysis.ok()) return analysis.status();
  m.mesh = analysis->imported.mesh;
  m.poses = analysis->stable;
  m.samples = afford::SampleSurface(m.mesh, 300, 5).points;
  const afford::BoundingBox box = afford::ComputeBoundingBox(m.mesh.vertices);
  m.centre = (box.min + box.max) / 2;
  m.diameter_m = (box.max - box.min).norm();
  auto start = Clock::now();
  auto views = afford::RenderModelViews(m.mesh);
  if (!views.ok()) return views.status();
  m.views = std::move(*views);
  *views_s += Ms(start) / 1000;
  if (!with_ppf) return m;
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
  *ppf_train_s += Ms(start) / 1000;
  return m;
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "cannot read %s\n", path.c_str());
    std::exit(1);
  }
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// The registered YCB objects in the PoseCNN frames, where the colour image shows them.
struct SeenObject {
  int frame;
  std::string model;
  int min_x, max_x, min_y, max_y;
};
const std::vector<SeenObject> kPoseCnnObjects = {
    {1, "YcbMustardBottle", 320, 410, 200, 450},   {1, "YcbTomatoSoupCan", 396, 465, 235, 380},
    {2, "ycb_bleach_cleanser", 212, 305, 30, 290}, {2, "YcbMasterChefCan", 300, 412, 150, 335},
    {2, "YcbTomatoSoupCan", 368, 508, 250, 372},   {3, "ycb_bowl", 335, 535, 260, 410},
    {3, "YcbTomatoSoupCan", 180, 278, 298, 452},   {4, "ycb_pitcher", 240, 450, 75, 345},
    {4, "YcbMustardBottle", 338, 441, 243, 445},   {5, "ycb_bleach_cleanser", 115, 240, 50, 325}};

// The median depth over the middle third of an object's box: the object's near surface.
double DepthInBox(const afford::OrganizedCloud& cloud, const SeenObject& o) {
  std::vector<float> depths;
  const int w = o.max_x - o.min_x, h = o.max_y - o.min_y;
  for (int y = o.min_y + h / 3; y <= o.max_y - h / 3; ++y) {
    for (int x = o.min_x + w / 3; x <= o.max_x - w / 3; ++x) {
      const float z = cloud.At(x, y).z();
      if (!std::isnan(z)) depths.push_back(z);
    }
  }
  if (depths.empty()) return 0;
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  return depths[depths.size() / 2];
}

// Which of a frame's seen objects a set of detections finds, and how many detections match none.
int FoundInRealFrame(const std::vector<Model>& models, const afford::OrganizedCloud& cloud,
                     int frame, const std::vector<Detection>& detections, int* seen,
                     int* unmatched) {
  int found = 0;
  std::vector<bool> matched(detections.size(), false);
  for (const SeenObject& o : kPoseCnnObjects) {
    if (o.frame != frame) continue;
    ++*seen;
    const double surface_z = DepthInBox(cloud, o);
    bool hit = false;
    for (size_t d = 0; d < detections.size(); ++d) {
      const Model& m = models[detections[d].model];
      if (m.name != o.model) continue;
      const Eigen::Vector3d c = detections[d].camera_from_object * m.centre;
      if (c.z() <= 0) continue;
      const double u = cloud.camera.fx_px * c.x() / c.z() + cloud.camera.cx_px;
      const double v = cloud.camera.fy_px * c.y() / c.z() + cloud.camera.cy_px;
      if (u < o.min_x || u > o.max_x || v < o.min_y || v > o.max_y ||
          std::abs(c.z() - surface_z) > 0.1)
        continue;
      matched[d] = true;
      hit = true;
    }
    found += hit;
  }
  for (size_t d = 0; d < detections.size(); ++d) {
    if (matched[d]) continue;
    ++*unmatched;
    // Named, with where it is, so that the README can say what the wrong answers are.
    const Model& m = models[detections[d].model];
    const Eigen::Vector3d c = detections[d].camera_from_object * m.centre;
    std::fprintf(stderr, "frame %d: %s at pixel (%.0f, %.0f), %.2f m matches no object\n", frame,
                 m.name.c_str(), cloud.camera.fx_px * c.x() / c.z() + cloud.camera.cx_px,
                 cloud.camera.fy_px * c.y() / c.z() + cloud.camera.cy_px, c.z());
  }
  return found;
}

// The models as RecognizeClusters takes them: views and stable poses' ups and probabilities.
std::vector<afford::RecognitionModel> RecognitionModelsOf(const std::vector<Model>& models) {
  std::vector<afford::RecognitionModel> out;
  for (const Model& m : models) {
    afford::RecognitionModel r{&m.views, {}};
    for (const auto& p : m.poses.poses) {
      r.stable_ups.push_back(p.up);
      r.stable_probabilities.push_back(p.probability);
    }
    out.push_back(r);
  }
  return out;
}

int RunRealFrames(const std::vector<Model>& models, const fs::path& dir,
                  const PpfSettings& ppf_settings, double views_s, double ppf_train_s) {
  const std::vector<afford::RecognitionModel> recognition_models = RecognitionModelsOf(models);
  double ours_ms = 0, ppf_ms = 0;
  int ours_found = 0, ppf_found = 0, seen = 0, ours_unmatched = 0, ppf_unmatched = 0,
      ppf_answers = 0;
  const int frames = 5;
  for (int f = 1; f <= frames; ++f) {
    char stem[16];
    std::snprintf(stem, sizeof(stem), "%06d", f);
    afford::EncodedDepthFrame encoded;
    encoded.camera = {640, 480, 1066.778, 1067.487, 312.9869, 241.3109, {}};  // LOV_camera.json
    encoded.encoding = afford::DepthEncoding::kPng16;
    encoded.depth_units_per_m = 10000;
    const std::string bytes = ReadFile(dir / (std::string(stem) + "-depth.png"));
    encoded.data = bytes;
    auto start = Clock::now();
    auto depth = afford::DecodeDepthFrame(encoded);
    if (!depth.ok()) {
      std::fprintf(stderr, "frame %d: %s\n", f, depth.status().ToString().c_str());
      return 1;
    }
    const afford::OrganizedCloud cloud = afford::BackProject(*depth, encoded.camera);
    auto segmentation = afford::SegmentScene(cloud);
    if (!segmentation.ok()) return 1;
    const double segment_ms = Ms(start);
    auto hypotheses = afford::RecognizeClusters(cloud, *segmentation, recognition_models, {});
    if (!hypotheses.ok()) return 1;
    ours_ms += Ms(start);
    std::vector<Detection> ours;
    for (const auto& h : *hypotheses) ours.push_back({h.model, h.camera_from_object});
    int s = 0;
    ours_found += FoundInRealFrame(models, cloud, f, ours, &s, &ours_unmatched);
    seen += s;

    if (ppf_settings.run) {
      start = Clock::now();
      const std::vector<Detection> ppf = PpfOnFrame(models, cloud, *segmentation, ppf_settings);
      ppf_ms += Ms(start) + segment_ms;
      s = 0;
      ppf_found += FoundInRealFrame(models, cloud, f, ppf, &s, &ppf_unmatched);
      ppf_answers += static_cast<int>(ppf.size());
    }
    std::fprintf(stderr,
                 "frame %d/%d: ours %d found, %.0f ms so far; PPF %d found, %.0f ms so far\n", f,
                 frames, ours_found, ours_ms, ppf_found, ppf_ms);
  }
  std::printf(
      "| method | objects found | answers matching no object | ms per frame | model preparation s "
      "(7 models) |\n");
  std::printf("|---|---|---|---|---|\n");
  std::printf("| views + CVFH (this service) | %d / %d | %d of %d | %.0f | %.1f |\n", ours_found,
              seen, ours_unmatched, ours_unmatched + ours_found, ours_ms / frames, views_s);
  std::printf("| OpenCV PPF + ICP | %d / %d | %d of %d | %.0f | %.1f |\n", ppf_found, seen,
              ppf_unmatched, ppf_answers, ppf_ms / frames, ppf_train_s);
  std::printf("| ratio (PPF / ours) | %.2f | | %.1f | |\n",
              ours_found > 0 ? static_cast<double>(ppf_found) / ours_found : 0, ppf_ms / ours_ms);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 10, objects = 4, catalogue = 0;
  PpfSettings ppf_settings;
  std::string real_dir;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--frames") frames = std::stoi(argv[i + 1]);
    if (flag == "--objects") objects = std::stoi(argv[i + 1]);
    if (flag == "--catalogue") catalogue = std::stoi(argv[i + 1]);
    if (flag == "--scene-step") ppf_settings.scene_step = std::stod(argv[i + 1]);
    if (flag == "--normal-neighbours") ppf_settings.normal_neighbours = std::stoi(argv[i + 1]);
    if (flag == "--scene-distance") ppf_settings.scene_distance_of_model = std::stod(argv[i + 1]);
    if (flag == "--icp-levels") ppf_settings.icp_levels = std::stoi(argv[i + 1]);
    if (flag == "--flip-normals") ppf_settings.flip_normals = std::stoi(argv[i + 1]) != 0;
    if (flag == "--our-icp") ppf_settings.our_icp = std::stoi(argv[i + 1]) != 0;
    if (flag == "--best-per-cluster") ppf_settings.best_per_cluster = std::stoi(argv[i + 1]) != 0;
    if (flag == "--ppf") ppf_settings.run = std::stoi(argv[i + 1]) != 0;
    if (flag == "--per-cluster") ppf_settings.per_cluster = std::stoi(argv[i + 1]) != 0;
    if (flag == "--real") real_dir = argv[i + 1];
    if (flag == "--poses") ppf_settings.poses_per_model = std::stoi(argv[i + 1]);
  }
  std::vector<Model> models;
  double views_s = 0, ppf_train_s = 0;
  if (!real_dir.empty()) {
    const fs::path dir = fs::path(real_dir) / "meshes" / "ycb";
    for (const char* file :
         {"ycb_mug.ply", "ycb_bowl.ply", "ycb_pitcher.ply", "ycb_bleach_cleanser.ply",
          "YcbMasterChefCan.obj", "YcbTomatoSoupCan.obj", "YcbMustardBottle.obj"}) {
      const fs::path path = dir / file;
      auto model = PrepareModel(path.stem().string(), ReadFile(path),
                                path.extension().string().substr(1), true, &views_s, &ppf_train_s);
      if (!model.ok()) {
        std::fprintf(stderr, "%s: %s\n", path.c_str(), model.status().ToString().c_str());
        return 1;
      }
      models.push_back(std::move(*model));
      std::fprintf(stderr, "prepared %s\n", file);
    }
    return RunRealFrames(models, fs::path(real_dir) / "scenes" / "posecnn", ppf_settings, views_s,
                         ppf_train_s);
  }
  for (const afford::DemoModel& demo : afford::MakeDemoModels()) {
    if (demo.name == "chair" || demo.name == "stool" || demo.name == "table") continue;
    auto model = PrepareModel(demo.name, afford::WritePlyBinary(demo.mesh), "ply", catalogue == 0,
                              &views_s, &ppf_train_s);
    if (!model.ok()) return 1;
    models.push_back(std::move(*model));
  }
  std::vector<afford::SceneModel> scene_models;
  for (const Model& m : models) scene_models.push_back({&m.mesh, &m.poses});
  const std::vector<afford::RecognitionModel> recognition_models = RecognitionModelsOf(models);
  if (catalogue > 0) {
    // How recognition time grows with the catalogue: the six models' views repeated until
    // there are `catalogue` models (matching scans every view; ICP runs stay bounded).
    for (int size : {static_cast<int>(recognition_models.size()), 20, catalogue}) {
      std::vector<afford::RecognitionModel> many;
      for (int i = 0; i < size; ++i)
        many.push_back(recognition_models[i % recognition_models.size()]);
      double ms = 0;
      for (int f = 0; f < frames; ++f) {
        afford::SceneOptions options;
        options.seed = 900 + f;
        auto scene = afford::RenderScene(
            scene_models, afford::RandomLayout(scene_models, objects, 0, 900 + f), options);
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

    // PPF on the points off the table, or on each cluster (segmentation time counted for it too).
    start = Clock::now();
    const std::vector<Detection> ppf = PpfOnFrame(models, cloud, *segmentation, ppf_settings);
    ppf_ms += Ms(start) + segment_ms;
    v = 0;
    ppf_found += Found(models, placed, *scene, ppf, &v);
    std::fprintf(stderr,
                 "frame %d/%d: ours %d found, %.0f ms so far; PPF %d found, %.0f ms so far\n",
                 f + 1, frames, ours_found, ours_ms, ppf_found, ppf_ms);
  }
  std::printf("| method | objects found | ms per frame | model preparation s (6 models) |\n");
  std::printf("|---|---|---|---|\n");
  std::printf("| views + CVFH (this service) | %d / %d (%.2f) | %.0f | %.1f |\n", ours_found,
              visible, static_cast<double>(ours_found) / visible, ours_ms / frames, views_s);
  std::printf("| OpenCV PPF + ICP | %d / %d (%.2f) | %.0f | %.1f |\n", ppf_found, visible,
              static_cast<double>(ppf_found) / visible, ppf_ms / frames, ppf_train_s);
  std::printf("| ratio (PPF / ours) | %.2f | %.1f | |\n",
              ours_found > 0 ? static_cast<double>(ppf_found) / ours_found : 0, ppf_ms / ours_ms);
  return 0;
}
