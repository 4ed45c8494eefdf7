#include "sim/synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/frames/png.h"
#include "core/geometry/primitives.h"
#include "core/render/rasterizer.h"

namespace afford {

namespace {

Eigen::Isometry3d CameraOnSphere(const SceneOptions& o) {
  const Eigen::Vector3d eye =
      o.look_at +
      o.camera_distance_m *
          Eigen::Vector3d(std::cos(o.camera_elevation_rad) * std::cos(o.camera_azimuth_rad),
                          std::cos(o.camera_elevation_rad) * std::sin(o.camera_azimuth_rad),
                          std::sin(o.camera_elevation_rad));
  return CameraLookingAt(eye, o.look_at);
}

// The object's pose on the table: its stable pose turned by yaw and moved, or that pose
// tilted about a horizontal axis and lowered until it touches the table.
Eigen::Isometry3d WorldFromObject(const TriangleMesh& mesh, const StablePoseResult& poses,
                                  const PlacedObject& p) {
  const int pose = p.stable_pose.value_or(0);
  Eigen::Isometry3d table_from_model = poses.poses[pose].table_from_model;
  if (!p.stable_pose) {
    Eigen::Isometry3d tilt = Eigen::Isometry3d::Identity();
    tilt.linear() = Eigen::AngleAxisd(p.tilt_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
    table_from_model = tilt * table_from_model;
    double lowest = 1e9;
    for (const Eigen::Vector3d& v : mesh.vertices)
      lowest = std::min(lowest, (table_from_model * v).z());
    table_from_model.pretranslate(Eigen::Vector3d(0, 0, -lowest));
  }
  Eigen::Isometry3d world_from_table = Eigen::Isometry3d::Identity();
  world_from_table.translation() = Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
  world_from_table.linear() =
      Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return world_from_table * table_from_model;
}

// The table as a 3 cm slab; a floor (more than 1 m across each way) as a grid of 25 cm
// tiles, so that the rasteriser, which drops a triangle reaching behind the camera, drops only
// the tiles there.
TriangleMesh SupportSurface(double half_size_m) {
  const double t = half_size_m;
  if (t <= 1.0) return MakeBox({-t, -t, -0.03}, {t, t, 0});
  TriangleMesh grid;
  const int n = static_cast<int>(std::ceil(2 * t / 0.25));
  const double step = 2 * t / n;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) grid.vertices.emplace_back(-t + i * step, -t + j * step, 0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + n + 1;
      grid.faces.emplace_back(a, b, b + 1);
      grid.faces.emplace_back(a, b + 1, a + 1);
    }
  }
  return grid;
}

}  // namespace

DepthNoiseModel RealSenseNoise() {
  DepthNoiseModel noise;
  noise.axial_sigma_at_1m = 0.08 / (385 * 0.05);
  noise.quantisation_at_1m = noise.axial_sigma_at_1m / 8;
  noise.edge_dropout = 0.8;
  noise.random_dropout = 0.03;
  return noise;
}

void AddDepthNoise(const DepthNoiseModel& noise, uint64_t seed, DepthImage& depth) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> uniform(0, 1);
  const int w = depth.width_px, h = depth.height_px;
  const std::vector<float> clean = depth.depth_m;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float& z = depth.depth_m[static_cast<size_t>(y) * w + x];
      if (!std::isfinite(z)) continue;
      bool edge = false;
      for (auto [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const float n = clean[static_cast<size_t>(ny) * w + nx];
        if (!std::isfinite(n) ||
            std::abs(n - clean[static_cast<size_t>(y) * w + x]) > noise.edge_jump_m) {
          edge = true;
        }
      }
      const double u = uniform(rng);
      if ((edge && u < noise.edge_dropout) || uniform(rng) < noise.random_dropout) {
        z = NAN;
        continue;
      }
      const double z2 = static_cast<double>(z) * z;
      const double noisy = z + noise.axial_sigma_at_1m * z2 * gauss(rng);
      const double step = noise.quantisation_at_1m * z2;
      z = static_cast<float>(std::round(noisy / step) * step);
    }
  }
}

namespace {
// Each drawn surface's colour, shaded by the cosine of its slant to the ray: the camera lights
// the scene (a Lambertian surface lit from the viewpoint), with a quarter of ambient light.
ColourImage ShadedColours(const std::vector<SceneModel>& models,
                          const std::vector<PlacedObject>& objects,
                          const std::vector<Eigen::Isometry3d>& camera_from_object,
                          const Eigen::Vector3d& table_up_in_camera, const CameraModel& camera,
                          const RenderBuffers& buffers) {
  constexpr Rgb kTable{200, 180, 150}, kUncoloured{160, 160, 160};
  ColourImage out{buffers.width_px, buffers.height_px,
                  std::vector<Rgb>(buffers.depth_m.size(), Rgb{})};
  for (int y = 0; y < buffers.height_px; ++y) {
    for (int x = 0; x < buffers.width_px; ++x) {
      const size_t p = buffers.Index(x, y);
      const int32_t face = buffers.face[p], object = buffers.object[p];
      if (face < 0) continue;
      Rgb colour = kTable;
      Eigen::Vector3d normal = table_up_in_camera;
      if (object >= 0) {
        const SceneModel& m = models[objects[object].model];
        colour = m.face_colours != nullptr ? (*m.face_colours)[face] : kUncoloured;
        normal = camera_from_object[object].linear() * m.mesh->FaceNormal(face);
      }
      const Eigen::Vector3d ray =
          Eigen::Vector3d((x - camera.cx_px) / camera.fx_px, (y - camera.cy_px) / camera.fy_px, 1)
              .normalized();
      const double shade = 0.25 + 0.75 * std::abs(normal.dot(ray));
      auto scaled = [&](uint8_t c) { return static_cast<uint8_t>(std::lround(c * shade)); };
      out.pixels[p] = {scaled(colour.r), scaled(colour.g), scaled(colour.b)};
    }
  }
  return out;
}
}  // namespace

absl::StatusOr<SyntheticScene> RenderScene(const std::vector<SceneModel>& models,
                                           const std::vector<PlacedObject>& objects,
                                           const SceneOptions& options) {
  SyntheticScene scene;
  scene.camera_from_world = CameraOnSphere(options);
  const CameraModel camera = options.camera;
  RenderBuffers buffers;
  buffers.Reset(camera.width_px, camera.height_px);
  RasterizeMesh(SupportSurface(options.table_half_size_m), scene.camera_from_world, camera, -1,
                buffers);
  for (size_t i = 0; i < objects.size(); ++i) {
    const PlacedObject& p = objects[i];
    if (p.model < 0 || p.model >= static_cast<int>(models.size())) {
      return absl::InvalidArgumentError(
          absl::StrCat("object ", i, " names model ", p.model, " of ", models.size()));
    }
    const SceneModel& m = models[p.model];
    if (m.face_colours != nullptr && m.face_colours->size() != m.mesh->faces.size()) {
      return absl::InvalidArgumentError(absl::StrCat("model ", p.model, " has ",
                                                     m.face_colours->size(), " face colours for ",
                                                     m.mesh->faces.size(), " faces"));
    }
    const int pose = p.stable_pose.value_or(0);
    if (pose < 0 || pose >= static_cast<int>(m.poses->poses.size())) {
      return absl::InvalidArgumentError(
          absl::StrCat("object ", i, " names stable pose ", pose, " of ", m.poses->poses.size()));
    }
    const Eigen::Isometry3d camera_from_object =
        scene.camera_from_world * WorldFromObject(*m.mesh, *m.poses, p);
    scene.camera_from_object.push_back(camera_from_object);
    RasterizeMesh(*m.mesh, camera_from_object, camera, static_cast<int32_t>(i), buffers);
  }
  scene.depth.width_px = camera.width_px;
  scene.depth.height_px = camera.height_px;
  scene.depth.depth_m.assign(buffers.depth_m.size(), NAN);
  scene.object_index.assign(buffers.depth_m.size(), -1);
  scene.visible_pixels.assign(objects.size(), 0);
  for (size_t p = 0; p < buffers.depth_m.size(); ++p) {
    if (buffers.depth_m[p] > 0) scene.depth.depth_m[p] = buffers.depth_m[p];
    // The table was drawn as object -1, which is also "nothing": faces tell them apart.
    if (buffers.face[p] >= 0 && buffers.object[p] >= 0) {
      scene.object_index[p] = buffers.object[p];
      ++scene.visible_pixels[buffers.object[p]];
    }
  }
  scene.colour =
      ShadedColours(models, objects, scene.camera_from_object,
                    scene.camera_from_world.linear() * Eigen::Vector3d::UnitZ(), camera, buffers);
  if (options.noise.enabled) AddDepthNoise(options.noise, options.seed, scene.depth);
  scene.depth_mm.assign(scene.depth.depth_m.size(), 0);
  for (size_t p = 0; p < scene.depth.depth_m.size(); ++p) {
    const float z = scene.depth.depth_m[p];
    if (std::isfinite(z)) {
      scene.depth_mm[p] = static_cast<uint16_t>(std::clamp(std::lround(z * 1000.0), 0L, 65535L));
      ++scene.depth.valid_pixels;
    }
  }
  return scene;
}

std::vector<PlacedObject> RandomLayout(const std::vector<SceneModel>& models, int count,
                                       double unstable_share, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  double radius = 0;
  for (const SceneModel& m : models) {
    const BoundingBox box = ComputeBoundingBox(m.mesh->vertices);
    radius = std::max(radius, box.Diagonal() / 2);
  }
  // Spots on a 3 x 2 grid (more rows for more objects), a diameter and 2 cm apart.
  const double spacing = 2 * radius + 0.02;
  const int columns = 3;
  const int rows = (count + columns - 1) / columns;
  std::vector<int> spots(static_cast<size_t>(rows * columns));
  for (size_t i = 0; i < spots.size(); ++i) spots[i] = static_cast<int>(i);
  std::shuffle(spots.begin(), spots.end(), rng);
  std::vector<PlacedObject> out;
  for (int i = 0; i < count; ++i) {
    PlacedObject p;
    p.model = static_cast<int>(uniform(rng) * models.size()) % static_cast<int>(models.size());
    const auto& poses = models[p.model].poses->poses;
    double pick = uniform(rng), sum = 0;
    int pose = 0;
    for (size_t k = 0; k < poses.size(); ++k) {
      sum += poses[k].probability;
      if (pick <= sum) {
        pose = static_cast<int>(k);
        break;
      }
    }
    if (uniform(rng) < unstable_share) {
      p.tilt_rad = (20 + 20 * uniform(rng)) * M_PI / 180;
    } else {
      p.stable_pose = pose;
    }
    const int row = spots[i] / columns, column = spots[i] % columns;
    p.x_m = (column - (columns - 1) / 2.0) * spacing;
    p.y_m = (row - (rows - 1) / 2.0) * spacing;
    p.yaw_rad = uniform(rng) * 2 * M_PI;
    out.push_back(p);
  }
  return out;
}

absl::StatusOr<std::string> EncodeDepthPng(const std::vector<uint16_t>& depth, int width,
                                           int height) {
  if (width <= 0 || height <= 0 || depth.size() != static_cast<size_t>(width) * height) {
    return absl::InvalidArgumentError("depth image size does not match its width and height");
  }
  const cv::Mat image(height, width, CV_16UC1, const_cast<uint16_t*>(depth.data()));
  return EncodePng(image);
}

}  // namespace afford
