#include "sim/synthetic_sequence.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/frames/png.h"
#include "core/geometry/primitives.h"
#include "core/render/label_render.h"
#include "core/render/rasterizer.h"
#include "sim/demo_models.h"

namespace afford {

// The table top as an image: a speckled light surface with the markers printed on it.
struct SyntheticSequence::Texture {
  cv::Mat bgr;
  double px_per_m = 0;
  double half_m = 0;
};

namespace {

constexpr double kTexturePxPerM = 1600;  // 0.6 mm per texel: finer than any camera pixel here

}  // namespace

SequenceSetup DemoToolTable(const std::vector<DemoModel>& demos) {
  auto on_table = [](double x, double y, double yaw_deg) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(x, y, 0);
    t.linear() =
        Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return t;
  };
  // Spaced so that nothing intersects; the tools lie as they were built (flat, +Z up).
  const std::vector<std::pair<std::string, Eigen::Isometry3d>> placed = {
      {"mug", on_table(-0.12, -0.1, 20)},     {"hammer", on_table(-0.2, 0.12, 0)},
      {"knife", on_table(-0.16, 0.03, -3)},   {"spoon", on_table(-0.02, -0.03, 3)},
      {"spatula", on_table(-0.02, -0.13, 0)}, {"bowl", on_table(0.17, 0.13, 0)}};
  SequenceSetup setup;
  for (const auto& [name, pose] : placed) {
    for (const DemoModel& d : demos) {
      if (d.name == name) setup.objects.push_back({name, &d.mesh, &d.part_labels, pose});
    }
  }
  setup.marker_centres = MarkerRing(12, 0.33);
  return setup;
}

std::vector<std::pair<int, Eigen::Vector2d>> MarkerRing(int count, double radius_m) {
  std::vector<std::pair<int, Eigen::Vector2d>> out;
  for (int i = 0; i < count; ++i) {
    const double a = 2 * M_PI * i / count;
    out.emplace_back(i, Eigen::Vector2d(radius_m * std::cos(a), radius_m * std::sin(a)));
  }
  return out;
}

std::vector<Eigen::Isometry3d> OrbitCameras(int frames, double distance_m, double elevation_low_rad,
                                            double elevation_high_rad, double azimuth_start_rad,
                                            double azimuth_span_rad,
                                            const Eigen::Vector3d& target) {
  std::vector<Eigen::Isometry3d> cameras;
  for (int i = 0; i < frames; ++i) {
    const double s = frames > 1 ? static_cast<double>(i) / (frames - 1) : 0.0;
    const double azimuth = azimuth_start_rad + azimuth_span_rad * s;
    const double elevation = elevation_low_rad + (elevation_high_rad - elevation_low_rad) * 0.5 *
                                                     (1 - std::cos(2 * M_PI * s));
    const Eigen::Vector3d eye =
        target + distance_m * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth),
                                              std::sin(elevation));
    cameras.push_back(CameraLookingAt(eye, target));
  }
  return cameras;
}

absl::StatusOr<SyntheticSequence> SyntheticSequence::Make(SequenceSetup setup) {
  ASSIGN_OR_RETURN(const int dictionary_id, MarkerDictionaryId(setup.markers.dictionary));
  auto texture = std::make_shared<Texture>();
  texture->px_per_m = kTexturePxPerM;
  texture->half_m = setup.table_half_size_m;
  const int side = static_cast<int>(std::lround(2 * setup.table_half_size_m * kTexturePxPerM));
  // Light speckle, blurred: texture for the eye, not strong enough to look like markers.
  cv::Mat noise(side, side, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0, 40);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 3);
  cv::Mat grey;
  noise.convertTo(grey, CV_8UC1, 1.0, 190);
  cv::Mat channels[3] = {grey * 0.85, grey * 0.95, grey};
  cv::merge(channels, 3, texture->bgr);
  try {
    const cv::Ptr<cv::aruco::Dictionary> dictionary =
        cv::aruco::getPredefinedDictionary(dictionary_id);
    const int marker_px =
        static_cast<int>(std::lround(setup.markers.marker_length_m * kTexturePxPerM));
    const int margin_px = marker_px / 4;  // white quiet zone around the print
    for (const auto& [id, centre] : setup.marker_centres) {
      if (id < 0 || id >= dictionary->bytesList.rows) {
        return absl::InvalidArgumentError(
            absl::StrCat("marker id ", id, " is not in ", setup.markers.dictionary));
      }
      const int u = static_cast<int>(std::lround((centre.x() + texture->half_m) * kTexturePxPerM));
      const int v = static_cast<int>(std::lround((texture->half_m - centre.y()) * kTexturePxPerM));
      const cv::Rect print(u - marker_px / 2 - margin_px, v - marker_px / 2 - margin_px,
                           marker_px + 2 * margin_px, marker_px + 2 * margin_px);
      if ((print & cv::Rect(0, 0, side, side)) != print) {
        return absl::InvalidArgumentError(absl::StrCat("marker ", id, " lies off the table"));
      }
      cv::Mat marker;
      cv::aruco::drawMarker(dictionary, id, marker_px, marker, 1);
      cv::Mat marker_bgr;
      cv::cvtColor(marker, marker_bgr, cv::COLOR_GRAY2BGR);
      texture->bgr(print).setTo(cv::Scalar(250, 250, 250));
      marker_bgr.copyTo(
          texture->bgr(cv::Rect(u - marker_px / 2, v - marker_px / 2, marker_px, marker_px)));
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("drawing the markers failed: ", e.what()));
  }
  SyntheticSequence sequence;
  sequence.setup_ = std::move(setup);
  sequence.texture_ = std::move(texture);
  return sequence;
}

absl::StatusOr<SequenceFrame> SyntheticSequence::Render(const Eigen::Isometry3d& camera_from_world,
                                                        uint64_t seed) const {
  constexpr int kSuper = 2;
  const CameraModel& c = setup_.camera;
  const CameraModel fine = Supersampled(c, kSuper);
  SequenceFrame frame;
  frame.camera_from_world = camera_from_world;

  // Table: the texture mapped by the plane's homography (texel -> world -> image).
  const Texture& t = *texture_;
  Eigen::Matrix3d world_from_texel;
  world_from_texel << 1 / t.px_per_m, 0, -t.half_m, 0, -1 / t.px_per_m, t.half_m, 0, 0, 1;
  Eigen::Matrix3d image_from_world_plane;  // K [r1 r2 t]
  image_from_world_plane << camera_from_world.linear().col(0), camera_from_world.linear().col(1),
      camera_from_world.translation();
  Eigen::Matrix3d k;
  k << fine.fx_px, 0, fine.cx_px, 0, fine.fy_px, fine.cy_px, 0, 0, 1;
  const Eigen::Matrix3d h = k * image_from_world_plane * world_from_texel;
  cv::Mat homography(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) homography.at<double>(r, col) = h(r, col);
  }
  cv::Mat colour;
  cv::warpPerspective(t.bgr, colour, homography, cv::Size(fine.width_px, fine.height_px),
                      cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(60, 55, 50));

  // Objects over it, shaded by their normals.
  RenderBuffers buffers;
  buffers.Reset(fine.width_px, fine.height_px);
  std::vector<Eigen::Isometry3d> camera_from_object;
  for (size_t i = 0; i < setup_.objects.size(); ++i) {
    camera_from_object.push_back(camera_from_world * setup_.objects[i].world_from_object);
    RasterizeMesh(*setup_.objects[i].mesh, camera_from_object[i], fine, static_cast<int>(i),
                  buffers);
  }
  const Eigen::Vector3d light_in_world = Eigen::Vector3d(0.3, -0.4, 1.0).normalized();
  const Eigen::Vector3d light = camera_from_world.linear() * light_in_world;
  for (int y = 0; y < fine.height_px; ++y) {
    for (int x = 0; x < fine.width_px; ++x) {
      const size_t i = buffers.Index(x, y);
      const int o = buffers.object[i];
      if (o < 0) continue;
      const Eigen::Vector3d n =
          camera_from_object[o].linear() * setup_.objects[o].mesh->FaceNormal(buffers.face[i]);
      const double shade = 0.35 + 0.65 * std::abs(n.dot(light));
      const double tint = 0.8 + 0.2 * ((o * 37) % 5) / 4.0;
      colour.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uchar>(120 * shade * tint), static_cast<uchar>(140 * shade),
                    static_cast<uchar>(170 * shade / tint));
    }
  }
  cv::Mat small;
  cv::resize(colour, small, cv::Size(c.width_px, c.height_px), 0, 0, cv::INTER_AREA);
  ASSIGN_OR_RETURN(frame.rgb_png, EncodePng(small));

  // Depth at the camera's resolution: the table slab and the objects.
  const CameraModel camera = c;
  RenderBuffers depth_buffers;
  depth_buffers.Reset(camera.width_px, camera.height_px);
  const double half = setup_.table_half_size_m;
  RasterizeMesh(MakeBox({-half, -half, -0.03}, {half, half, 0}), camera_from_world, camera, -1,
                depth_buffers);
  for (size_t i = 0; i < setup_.objects.size(); ++i) {
    RasterizeMesh(*setup_.objects[i].mesh, camera_from_object[i], camera, static_cast<int>(i),
                  depth_buffers);
  }
  DepthImage depth;
  depth.width_px = camera.width_px;
  depth.height_px = camera.height_px;
  depth.depth_m.assign(depth_buffers.depth_m.size(), NAN);
  for (size_t p = 0; p < depth.depth_m.size(); ++p) {
    if (depth_buffers.depth_m[p] > 0) depth.depth_m[p] = depth_buffers.depth_m[p];
  }
  if (setup_.noise.enabled) AddDepthNoise(setup_.noise, seed, depth);
  frame.depth_mm.assign(depth.depth_m.size(), 0);
  for (size_t p = 0; p < depth.depth_m.size(); ++p) {
    const float z = depth.depth_m[p];
    if (std::isfinite(z)) {
      frame.depth_mm[p] = static_cast<uint16_t>(std::clamp(std::lround(z * 1000.0), 0L, 65535L));
    }
  }
  return frame;
}

absl::Status WriteSequenceFiles(const SyntheticSequence& sequence,
                                const std::vector<Eigen::Isometry3d>& cameras,
                                const std::string& dir, uint64_t seed,
                                const std::function<void(int done)>& progress) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const char* sub : {"rgb", "depth", "truth/labels"}) {
    fs::create_directories(fs::path(dir) / sub, ec);
    if (ec) return absl::InternalError(absl::StrCat("cannot create ", dir, "/", sub));
  }
  auto write = [](const fs::path& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return out ? absl::OkStatus()
               : absl::InternalError(absl::StrCat("cannot write ", path.string()));
  };
  auto matrix_json = [](const Eigen::Isometry3d& t) {
    std::string out = "[";
    for (int r = 0; r < 4; ++r) {
      absl::StrAppend(&out, r ? ", [" : "[");
      for (int c = 0; c < 4; ++c) {
        char number[32];
        std::snprintf(number, sizeof number, "%.12g", t.matrix()(r, c));
        absl::StrAppend(&out, c ? ", " : "", number);
      }
      absl::StrAppend(&out, "]");
    }
    return out + "]";
  };
  const SequenceSetup& setup = sequence.setup();
  CameraModel camera = setup.camera;
  std::string camera_list = "{\"camera_from_world\": [\n";
  for (size_t i = 0; i < cameras.size(); ++i) {
    ASSIGN_OR_RETURN(const SequenceFrame frame, sequence.Render(cameras[i], seed + i));
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.png", i);
    RETURN_IF_ERROR(write(fs::path(dir) / "rgb" / name, frame.rgb_png));
    ASSIGN_OR_RETURN(const std::string depth_png,
                     EncodeDepthPng(frame.depth_mm, setup.camera.width_px, setup.camera.height_px));
    RETURN_IF_ERROR(write(fs::path(dir) / "depth" / name, depth_png));
    std::vector<LabelledModel> models;
    for (const SequenceObject& o : setup.objects) {
      models.push_back({o.mesh, o.labels, cameras[i] * o.world_from_object});
    }
    ASSIGN_OR_RETURN(const std::string labels, EncodeLabelPalettePng(RenderLabelImage(
                                                   models, camera, LabelRenderMode::kRasterize)));
    RETURN_IF_ERROR(write(fs::path(dir) / "truth" / "labels" / name, labels));
    absl::StrAppend(&camera_list, i ? ",\n" : "", "  ", matrix_json(cameras[i]));
    if (progress) progress(static_cast<int>(i + 1));
  }
  RETURN_IF_ERROR(write(fs::path(dir) / "truth" / "cameras.json", camera_list + "\n]}\n"));
  std::string poses = "{\"objects\": [\n";
  for (size_t o = 0; o < setup.objects.size(); ++o) {
    absl::StrAppend(&poses, o ? ",\n" : "", "  {\"model\": \"", setup.objects[o].model,
                    "\", \"camera_from_object\": ",
                    matrix_json(cameras.front() * setup.objects[o].world_from_object), "}");
  }
  return write(fs::path(dir) / "truth" / "first_poses.json", poses + "\n]}\n");
}

}  // namespace afford
