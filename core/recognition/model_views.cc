#include "core/recognition/model_views.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>

#include "absl/strings/str_cat.h"
#include "core/base/stopwatch.h"
#include "core/geometry/camera.h"
#include "core/geometry/nearest_points.h"
#include "core/geometry/point_sets.h"
#include "core/geometry/primitives.h"
#include "core/recognition/parallel.h"
#include "core/render/rasterizer.h"

namespace afford {

using recognition_internal::RunInParallel;

std::string ViewOptionsKey(const ViewOptions& o) {
  return absl::StrCat("views-v3 subdiv=", o.sphere_subdivisions, " dist=", o.min_distance_m,
                      " voxel=", o.voxel_m, " normal=", o.normal_radius_m,
                      " width=", o.render_width_px, " points=", o.max_view_points);
}

std::vector<Eigen::Vector3f> ThinEvenly(const std::vector<Eigen::Vector3f>& points, double voxel_m,
                                        int max_points) {
  const size_t most = static_cast<size_t>(std::max(max_points, 1));
  if (points.size() <= most) return points;
  // A surface's points grow with the square of the grid's inverse: start there, and coarsen
  // by 10% until few enough cells are left. Each cell keeps its point nearest the cell's mean
  // (a point of the surface: a mean is pulled inside at edges and corners).
  double cell = voxel_m * std::sqrt(static_cast<double>(points.size()) / most);
  while (true) {
    std::map<std::array<int64_t, 3>, std::vector<size_t>> cells;
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3f& p = points[i];
      cells[{static_cast<int64_t>(std::floor(p.x() / cell)),
             static_cast<int64_t>(std::floor(p.y() / cell)),
             static_cast<int64_t>(std::floor(p.z() / cell))}]
          .push_back(i);
    }
    if (cells.size() <= most) {
      std::vector<Eigen::Vector3f> kept;
      kept.reserve(cells.size());
      for (const auto& [key, members] : cells) {
        Eigen::Vector3f mean = Eigen::Vector3f::Zero();
        for (const size_t i : members) mean += points[i];
        mean /= static_cast<float>(members.size());
        size_t nearest = members[0];
        for (const size_t i : members)
          if ((points[i] - mean).squaredNorm() < (points[nearest] - mean).squaredNorm())
            nearest = i;
        kept.push_back(points[nearest]);
      }
      return kept;
    }
    cell *= 1.1;
  }
}

namespace {

constexpr char kViewsMagic[4] = {'A', 'F', 'V', 'W'};
constexpr uint32_t kViewsFormat = 1;

template <typename T>
void Put(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <typename T>
void PutArray(std::string& out, const T* values, size_t count) {
  out.append(reinterpret_cast<const char*>(values), sizeof(T) * count);
}

// Reads from a byte range, failing (not crashing) on truncation.
class Reader {
 public:
  explicit Reader(std::string_view bytes) : bytes_(bytes) {}
  template <typename T>
  bool Get(T& value) {
    return GetArray(&value, 1);
  }
  template <typename T>
  bool GetArray(T* values, size_t count) {
    const size_t size = sizeof(T) * count;
    if (count > bytes_.size() || size > bytes_.size() - at_) return false;
    if (size > 0) std::memcpy(values, bytes_.data() + at_, size);  // an empty array may be null
    at_ += size;
    return true;
  }
  bool AtEnd() const { return at_ == bytes_.size(); }

 private:
  std::string_view bytes_;
  size_t at_ = 0;
};

}  // namespace

std::string SerializeModelViews(const ModelViews& views) {
  std::string out;
  out.append(kViewsMagic, 4);
  Put(out, kViewsFormat);
  Put(out, static_cast<uint32_t>(views.views.size()));
  for (const ModelView& v : views.views) {
    PutArray(out, v.view_from_model.matrix().data(), 16);
    Put(out, static_cast<uint32_t>(v.points.size()));
    for (const Eigen::Vector3f& p : v.points) PutArray(out, p.data(), 3);
    for (const auto& kind : v.signatures) {
      Put(out, static_cast<uint32_t>(kind.size()));
      for (const ViewSignature& s : kind) {
        Put(out, static_cast<uint32_t>(s.histogram.size()));
        PutArray(out, s.histogram.data(), s.histogram.size());
        PutArray(out, s.centroid.data(), 3);
        PutArray(out, s.normal.data(), 3);
        PutArray(out, s.roll_histogram.data(), s.roll_histogram.size());
      }
    }
  }
  return out;
}

absl::StatusOr<ModelViews> DeserializeModelViews(std::string_view bytes) {
  auto corrupt = [](const char* what) {
    return absl::DataLossError(absl::StrCat("stored model views are corrupt: ", what));
  };
  Reader in(bytes);
  char magic[4];
  uint32_t format = 0, count = 0;
  if (!in.GetArray(magic, 4) || std::memcmp(magic, kViewsMagic, 4) != 0)
    return corrupt("no header");
  if (!in.Get(format) || format != kViewsFormat) return corrupt("unknown format version");
  if (!in.Get(count)) return corrupt("truncated");
  ModelViews out;
  for (uint32_t i = 0; i < count; ++i) {
    ModelView v;
    uint32_t points = 0;
    if (!in.GetArray(v.view_from_model.matrix().data(), 16) || !in.Get(points)) {
      return corrupt("truncated view");
    }
    v.points.resize(points);
    for (Eigen::Vector3f& p : v.points) {
      if (!in.GetArray(p.data(), 3)) return corrupt("truncated points");
    }
    for (auto& kind : v.signatures) {
      uint32_t signatures = 0;
      if (!in.Get(signatures)) return corrupt("truncated signatures");
      for (uint32_t k = 0; k < signatures; ++k) {
        ViewSignature s;
        uint32_t bins = 0;
        if (!in.Get(bins) || bins > 4096) return corrupt("bad histogram");
        s.histogram.resize(bins);
        if (!in.GetArray(s.histogram.data(), bins) || !in.GetArray(s.centroid.data(), 3) ||
            !in.GetArray(s.normal.data(), 3) ||
            !in.GetArray(s.roll_histogram.data(), s.roll_histogram.size())) {
          return corrupt("truncated signature");
        }
        kind.push_back(std::move(s));
      }
    }
    out.views.push_back(std::move(v));
  }
  if (!in.AtEnd()) return corrupt("trailing bytes");
  IndexModelViews(out);
  return out;
}

PooledSignatures PoolSignatures(const ModelViews& views, int kind) {
  PooledSignatures out;
  size_t bins = 0;
  for (const ModelView& view : views.views) {
    for (const ViewSignature& s : view.signatures[kind]) {
      if (bins == 0) bins = s.histogram.size();
      if (s.histogram.size() != bins) return {};
    }
  }
  out.bins = bins;
  out.blocks = (bins + kPooledBins - 1) / kPooledBins;
  for (uint32_t v = 0; v < views.views.size(); ++v) {
    const std::vector<ViewSignature>& signatures = views.views[v].signatures[kind];
    for (uint32_t s = 0; s < signatures.size(); ++s) {
      const std::vector<float> pooled = PoolHistogram(signatures[s].histogram);
      out.rows.insert(out.rows.end(), pooled.begin(), pooled.end());
      out.owners.emplace_back(v, s);
    }
  }
  return out;
}

bool IndexesSignatures(const PooledSignatures& index, const ModelViews& views, int kind) {
  size_t count = 0;
  for (const ModelView& view : views.views) count += view.signatures[kind].size();
  return index.owners.size() == count && index.rows.size() == count * index.blocks;
}

void IndexModelViews(ModelViews& views) {
  for (int kind = 0; kind < 3; ++kind) views.pooled[kind] = PoolSignatures(views, kind);
  views.round = FindRoundAxes(views.views);
  views.spacing_m = PointSpacing(views.views);
}

float PointSpacing(const std::vector<ModelView>& views) {
  std::vector<float> per_view;
  for (const ModelView& view : views) {
    if (view.points.size() < 2) continue;
    const NearestPoints index(view.points);
    std::vector<float> nearest;
    int found[NearestPoints::kFew];
    float sqs[NearestPoints::kFew], beyond = 0;
    for (const Eigen::Vector3f& p : Subsample(view.points, 100)) {
      // The nearest other than the point itself (within 10 cm: views are downsampled to mm).
      if (index.NearestFew(p, 0.01f, found, sqs, &beyond) >= 2)
        nearest.push_back(std::sqrt(sqs[1]));
    }
    if (nearest.empty()) continue;
    std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2, nearest.end());
    per_view.push_back(nearest[nearest.size() / 2]);
  }
  if (per_view.empty()) return 0;
  std::nth_element(per_view.begin(), per_view.begin() + per_view.size() / 2, per_view.end());
  return per_view[per_view.size() / 2];
}

RoundAxes FindRoundAxes(const std::vector<ModelView>& views, double tolerance_m) {
  std::vector<Eigen::Vector3f> surface;
  for (const ModelView& view : views) {
    const Eigen::Isometry3f model_from_view = view.view_from_model.inverse().cast<float>();
    for (const Eigen::Vector3f& p : Subsample(view.points, 100))
      surface.push_back(model_from_view * p);
  }
  return FindRoundAxes(surface, tolerance_m);
}

namespace {

// The view camera on `direction` (model frame, unit) from `target`, looking at it. Its roll
// is arbitrary: it is rolled upright about the model's +Z, or about +X for views from within
// 25 degrees of +Z or -Z, so that the image's up is never near the view direction.
Eigen::Isometry3d ViewCamera(const Eigen::Vector3d& target, const Eigen::Vector3d& direction,
                             double distance) {
  const Eigen::Vector3d forward = -direction;
  const Eigen::Vector3d up =
      std::abs(forward.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  return CameraLookingAlong(target + distance * direction, forward, up);
}

}  // namespace

absl::StatusOr<ModelViews> RenderModelViews(const TriangleMesh& mesh, const ViewOptions& options,
                                            ViewTimings* timings,
                                            const std::function<bool()>& cancelled) {
  if (mesh.faces.empty()) return absl::InvalidArgumentError("mesh has no faces to render");
  if (options.render_width_px < 64 || options.threads < 1) {
    return absl::InvalidArgumentError("views need a render width of at least 64 px and a thread");
  }
  const BoundingBox box = ComputeBoundingBox(mesh.vertices);
  const Eigen::Vector3d centre = (box.min + box.max) / 2;
  const double radius = box.Diagonal() / 2;
  const double distance = std::max(options.min_distance_m, 2.5 * radius);
  const TriangleMesh sphere = MakeIcosphere(1.0, options.sphere_subdivisions);
  const CameraModel camera = KinectCamera(options.render_width_px);

  std::vector<std::optional<ModelView>> rendered(sphere.vertices.size());
  std::vector<ViewTimings> per_thread(options.threads);
  std::vector<RenderBuffers> buffers_of_thread(options.threads);
  std::atomic<bool> stop{false};
  RunInParallel(sphere.vertices.size(), options.threads, [&](size_t i, int thread) {
    if (stop || (cancelled && cancelled())) {
      stop = true;
      return;
    }
    ViewTimings& t = per_thread[thread];
    RenderBuffers& buffers = buffers_of_thread[thread];
    auto start = std::chrono::steady_clock::now();
    ModelView view;
    view.view_from_model = ViewCamera(centre, sphere.vertices[i].normalized(), distance);
    buffers.Reset(camera.width_px, camera.height_px);
    RasterizeMesh(mesh, view.view_from_model, camera, 0, buffers);
    std::vector<Eigen::Vector3f> points;
    for (int y = 0; y < camera.height_px; ++y) {
      for (int x = 0; x < camera.width_px; ++x) {
        const float z = buffers.depth_m[buffers.Index(x, y)];
        if (z <= 0) continue;
        points.emplace_back(static_cast<float>((x - camera.cx_px) / camera.fx_px * z),
                            static_cast<float>((y - camera.cy_px) / camera.fy_px * z), z);
      }
    }
    t.render_s += SecondsSince(start);
    if (points.size() < 50) return;
    start = std::chrono::steady_clock::now();
    const std::vector<Eigen::Vector3f> downsampled = DownsampleToVoxels(points, options.voxel_m);
    view.points = ThinEvenly(downsampled, options.voxel_m, options.max_view_points);
    t.downsample_s += SecondsSince(start);
    view.signatures = DescribeView(downsampled, options.voxel_m, options.normal_radius_m,
                                   {kAllViewDescriptors.begin(), kAllViewDescriptors.end()}, &t);
    rendered[i] = std::move(view);
  });
  if (stop) return absl::CancelledError("view rendering cancelled");

  ModelViews out;
  for (auto& view : rendered) {
    if (view) out.views.push_back(std::move(*view));
  }
  IndexModelViews(out);
  if (timings != nullptr) {
    for (const ViewTimings& t : per_thread) timings->Add(t);
  }
  if (out.views.empty()) return absl::InvalidArgumentError("no view of the mesh had enough points");
  return out;
}

ViewDirections DirectionsOf(const ModelViews& views) {
  ViewDirections out;
  std::vector<Eigen::Vector3d> eyes;
  for (const ModelView& v : views.views) eyes.push_back(v.view_from_model.inverse().translation());
  // The viewpoints sit evenly on a sphere around the target: their mean is its centre.
  for (const Eigen::Vector3d& eye : eyes) out.target += eye;
  out.target /= static_cast<double>(std::max<size_t>(eyes.size(), 1));
  for (const Eigen::Vector3d& eye : eyes) out.directions.push_back((eye - out.target).normalized());
  return out;
}

// The view taken from nearest the direction the camera sees the model from at
// `camera_from_object`.
size_t NearestView(const ViewDirections& directions, const Eigen::Isometry3d& camera_from_object) {
  const Eigen::Vector3d eye = camera_from_object.inverse().translation();
  const Eigen::Vector3d towards_camera = (eye - directions.target).normalized();
  size_t nearest = 0;
  double best = -2;
  for (size_t i = 0; i < directions.directions.size(); ++i) {
    const double c = directions.directions[i].dot(towards_camera);
    if (c > best) {
      best = c;
      nearest = i;
    }
  }
  return nearest;
}

// The model's surface as the camera sees it with the model at `camera_from_object`: the points
// of the nearest view, moved into the camera frame.
std::vector<Eigen::Vector3f> VisibleSurface(const ModelViews& views,
                                            const ViewDirections& directions,
                                            const Eigen::Isometry3d& camera_from_object) {
  const ModelView& view = views.views[NearestView(directions, camera_from_object)];
  return Transformed(view.points,
                     (camera_from_object * view.view_from_model.inverse()).cast<float>());
}

}  // namespace afford
