// Paper 001's pipeline, measured on the synthetic marker sequence (core/synthetic_sequence):
//   render  label-image time per frame, rasterised vs the paper's point projection, and how
//           much of the object area point projection leaves empty as meshes get denser
//   motion  camera-motion error of the paper's per-component average, the rotation mean and
//           the joint PnP, with marker poses from the image alone or refined by depth, and
//           the mean IoU of the label images each gives
//   write   a sequence as files (for bench/annotation_bench.sh: annotation through the server)
//   picture a labelled frame for the README
// Usage: annotation_bench render|motion [--frames N] | write DIR [--frames N] | picture OUT.png

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/geometry/primitives.h"
#include "core/parts/aruco_motion.h"
#include "core/render/label_render.h"
#include "sim/demo_models.h"
#include "sim/synthetic_sequence.h"

namespace afford {
namespace {

double Ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Midpoint subdivision: every triangle into four; a new vertex takes its edge's first label.
void Subdivide(TriangleMesh& mesh, std::vector<PartLabel>& labels) {
  std::map<std::pair<int, int>, int> midpoint;
  auto mid = [&](int a, int b) {
    const std::pair<int, int> key(std::min(a, b), std::max(a, b));
    auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    mesh.vertices.push_back(0.5 * (mesh.vertices[a] + mesh.vertices[b]));
    labels.push_back(labels[key.first]);
    const int id = static_cast<int>(mesh.vertices.size()) - 1;
    midpoint[key] = id;
    return id;
  };
  std::vector<Eigen::Vector3i> faces;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
    faces.emplace_back(f[0], ab, ca);
    faces.emplace_back(ab, f[1], bc);
    faces.emplace_back(ca, bc, f[2]);
    faces.emplace_back(ab, bc, ca);
  }
  mesh.faces = std::move(faces);
}

int Render(int frames) {
  const std::vector<DemoModel> demos = MakeDemoModels();
  SequenceSetup setup = DemoToolTable(demos);
  const std::vector<Eigen::Isometry3d> cameras =
      OrbitCameras(frames, 0.75, 50 * M_PI / 180, 65 * M_PI / 180, -M_PI / 2, M_PI);
  const CameraModel camera = setup.camera;
  // Own copies of the meshes, subdivided level by level.
  std::vector<TriangleMesh> meshes;
  std::vector<std::vector<PartLabel>> labels;
  for (const SequenceObject& o : setup.objects) {
    meshes.push_back(*o.mesh);
    labels.push_back(*o.labels);
  }
  std::printf(
      "| subdivisions | vertices (6 objects) | rasterise ms/frame | points ms/frame | object "
      "pixels left empty by points | mean IoU points vs rasterised |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (int level = 0; level <= 4; ++level) {
    if (level > 0) {
      for (size_t m = 0; m < meshes.size(); ++m) Subdivide(meshes[m], labels[m]);
    }
    size_t vertices = 0;
    for (const TriangleMesh& m : meshes) vertices += m.vertices.size();
    std::vector<double> raster_ms, points_ms;
    long object_pixels = 0, empty = 0;
    LabelIou iou;
    for (const Eigen::Isometry3d& c : cameras) {
      std::vector<LabelledModel> models;
      for (size_t m = 0; m < meshes.size(); ++m) {
        models.push_back({&meshes[m], &labels[m], c * setup.objects[m].world_from_object});
      }
      auto start = std::chrono::steady_clock::now();
      const LabelImage raster = RenderLabelImage(models, camera, LabelRenderMode::kRasterize);
      raster_ms.push_back(Ms(start));
      start = std::chrono::steady_clock::now();
      const LabelImage points = RenderLabelImage(models, camera, LabelRenderMode::kPointProjection);
      points_ms.push_back(Ms(start));
      for (size_t i = 0; i < raster.labels.size(); ++i) {
        if (raster.labels[i] == PartLabel::kBackground) continue;
        ++object_pixels;
        empty += points.labels[i] == PartLabel::kBackground;
      }
      iou.Add(points, raster);
    }
    std::printf("| %d | %zu | %.1f | %.1f | %.1f%% | %.3f |\n", level, vertices, Median(raster_ms),
                Median(points_ms), 100.0 * empty / std::max(1L, object_pixels), iou.Mean());
  }
  return 0;
}

int Motion(int frames) {
  const std::vector<DemoModel> demos = MakeDemoModels();
  absl::StatusOr<SyntheticSequence> sequence = SyntheticSequence::Make(DemoToolTable(demos));
  if (!sequence.ok()) {
    std::fprintf(stderr, "%s\n", std::string(sequence.status().message()).c_str());
    return 1;
  }
  const SequenceSetup& setup = sequence->setup();
  const std::vector<Eigen::Isometry3d> cameras =
      OrbitCameras(frames, 0.75, 45 * M_PI / 180, 70 * M_PI / 180, -M_PI / 2, M_PI);
  const CameraModel camera = setup.camera;
  struct Run {
    std::vector<double> deg, mm;
    LabelIou iou;
    int lost = 0;
  };
  std::map<std::pair<int, bool>, Run> runs;  // (method, image only)
  std::vector<MarkerPose> first[2];
  std::vector<double> detect_ms, depth_ms;
  for (int i = 0; i < frames; ++i) {
    absl::StatusOr<SequenceFrame> frame = sequence->Render(cameras[i], 1000 + i);
    if (!frame.ok()) return 1;
    auto start = std::chrono::steady_clock::now();
    absl::StatusOr<std::vector<MarkerPose>> image_only =
        DetectMarkers(frame->rgb_png, setup.camera, setup.markers);
    detect_ms.push_back(Ms(start));
    if (!image_only.ok()) return 1;
    DepthImage depth;
    depth.width_px = setup.camera.width_px;
    depth.height_px = setup.camera.height_px;
    for (uint16_t v : frame->depth_mm) depth.depth_m.push_back(v ? v / 1000.0f : NAN);
    std::vector<MarkerPose> with_depth = *image_only;
    start = std::chrono::steady_clock::now();
    RefineMarkersWithDepth(depth, setup.camera, setup.markers.marker_length_m, with_depth);
    depth_ms.push_back(Ms(start));
    if (i == 0) {
      first[0] = with_depth;
      first[1] = *image_only;
      continue;
    }
    const Eigen::Isometry3d truth = cameras[0] * cameras[i].inverse();
    std::vector<LabelledModel> true_models;
    for (const SequenceObject& o : setup.objects) {
      true_models.push_back({o.mesh, o.labels, cameras[i] * o.world_from_object});
    }
    const LabelImage true_labels =
        RenderLabelImage(true_models, camera, LabelRenderMode::kRasterize);
    for (bool only_image : {false, true}) {
      for (MotionAverage method :
           {MotionAverage::kPaperEuler, MotionAverage::kRotationMean, MotionAverage::kJointPnp}) {
        Run& run = runs[{static_cast<int>(method), only_image}];
        absl::StatusOr<CameraMotion> motion =
            EstimateCameraMotion(first[only_image], only_image ? *image_only : with_depth,
                                 setup.camera, setup.markers.marker_length_m, method);
        if (!motion.ok()) {
          ++run.lost;
          continue;
        }
        run.deg.push_back(RotationAngleDeg(motion->first_from_current.linear(), truth.linear()));
        run.mm.push_back(1000 *
                         (motion->first_from_current.translation() - truth.translation()).norm());
        std::vector<LabelledModel> models;
        const Eigen::Isometry3d current_from_first = motion->first_from_current.inverse();
        for (const SequenceObject& o : setup.objects) {
          models.push_back(
              {o.mesh, o.labels, current_from_first * cameras[0] * o.world_from_object});
        }
        run.iou.Add(RenderLabelImage(models, camera, LabelRenderMode::kRasterize), true_labels);
      }
    }
  }
  const char* names[] = {"paper: per-component average", "rotation mean, outliers rejected",
                         "joint PnP over all corners"};
  std::printf(
      "%d frames; marker detection %.1f ms/frame, depth refinement %.2f ms/frame (medians)\n\n",
      frames, Median(detect_ms), Median(depth_ms));
  std::printf(
      "| marker poses | camera motion | rotation err deg (median / max) | translation err mm "
      "(median / max) | mean IoU of label images | frames lost |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (bool only_image : {true, false}) {
    for (int method = 0; method < 3; ++method) {
      const Run& run = runs[{method, only_image}];
      std::printf("| %s | %s | %.3f / %.3f | %.2f / %.2f | %.3f | %d |\n",
                  only_image ? "image only (paper)" : "image + depth", names[method],
                  Median(run.deg), *std::max_element(run.deg.begin(), run.deg.end()),
                  Median(run.mm), *std::max_element(run.mm.begin(), run.mm.end()), run.iou.Mean(),
                  run.lost);
    }
  }
  return 0;
}

// A frame of the sequence, its label image blended over it (rasterised) and the paper's point
// projection of the same poses, side by side: the README's picture.
int Picture(const std::string& path) {
  const std::vector<DemoModel> demos = MakeDemoModels();
  absl::StatusOr<SyntheticSequence> sequence = SyntheticSequence::Make(DemoToolTable(demos));
  if (!sequence.ok()) return 1;
  const Eigen::Isometry3d camera_from_world =
      OrbitCameras(5, 0.7, 55 * M_PI / 180, 55 * M_PI / 180, -M_PI / 2, M_PI)[1];
  absl::StatusOr<SequenceFrame> frame = sequence->Render(camera_from_world, 3);
  if (!frame.ok()) return 1;
  std::vector<LabelledModel> models;
  for (const SequenceObject& o : sequence->setup().objects) {
    models.push_back({o.mesh, o.labels, camera_from_world * o.world_from_object});
  }
  const CameraModel camera = sequence->setup().camera;
  const cv::Mat rgb = cv::imdecode(std::vector<uchar>(frame->rgb_png.begin(), frame->rgb_png.end()),
                                   cv::IMREAD_COLOR);
  auto palette = [&](const LabelImage& image, bool blend) {
    cv::Mat out = blend ? rgb.clone() : cv::Mat(rgb.size(), CV_8UC3, cv::Scalar(0, 0, 0));
    for (int y = 0; y < image.height_px; ++y) {
      for (int x = 0; x < image.width_px; ++x) {
        const PartLabel l = image.At(x, y);
        if (l == PartLabel::kBackground) continue;
        const Rgb c = PartLabelColour(l);
        cv::Vec3b& p = out.at<cv::Vec3b>(y, x);
        p = blend ? cv::Vec3b((p[0] + 2 * c.b) / 3, (p[1] + 2 * c.g) / 3, (p[2] + 2 * c.r) / 3)
                  : cv::Vec3b(c.b, c.g, c.r);
      }
    }
    return out;
  };
  cv::Mat row;
  cv::hconcat(
      std::vector<cv::Mat>{
          rgb, palette(RenderLabelImage(models, camera, LabelRenderMode::kRasterize), true),
          palette(RenderLabelImage(models, camera, LabelRenderMode::kPointProjection), false)},
      row);
  cv::Mat small;
  cv::resize(row, small, cv::Size(), 0.6, 0.6, cv::INTER_AREA);
  return cv::imwrite(path, small) ? 0 : 1;
}

int Write(const std::string& dir, int frames) {
  const std::vector<DemoModel> demos = MakeDemoModels();
  absl::StatusOr<SyntheticSequence> sequence = SyntheticSequence::Make(DemoToolTable(demos));
  if (!sequence.ok()) return 1;
  const std::vector<Eigen::Isometry3d> cameras =
      OrbitCameras(frames, 0.75, 45 * M_PI / 180, 70 * M_PI / 180, -M_PI / 2, 2 * M_PI * 0.9);
  const absl::Status written = WriteSequenceFiles(*sequence, cameras, dir, 5, [&](int done) {
    if (done % 25 == 0 || done == frames)
      std::fprintf(stderr, "\rwrote %d/%d frames", done, frames);
  });
  std::fprintf(stderr, "\n");
  if (!written.ok()) {
    std::fprintf(stderr, "%s\n", std::string(written.message()).c_str());
    return 1;
  }
  return 0;
}

}  // namespace
}  // namespace afford

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: annotation_bench render|motion [--frames N] | write DIR [--frames N]\n");
    return 2;
  }
  const std::string mode = argv[1];
  int frames = mode == "write" ? 300 : 60;
  for (int i = 2; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--frames") frames = std::atoi(argv[i + 1]);
  }
  if (mode == "render") return afford::Render(frames);
  if (mode == "motion") return afford::Motion(frames);
  if (mode == "write" && argc >= 3) return afford::Write(argv[2], frames);
  if (mode == "picture" && argc >= 3) return afford::Picture(argv[2]);
  std::fprintf(stderr, "unknown mode '%s'\n", mode.c_str());
  return 2;
}
