#include "core/view_recognition.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

#include <pcl/common/centroid.h>
#include <pcl/features/crh.h>
#include <pcl/features/cvfh.h>
#include <pcl/features/esf.h>
#include <pcl/features/normal_3d.h>
#include <pcl/features/vfh.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/recognition/crh_alignment.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_2D.h>
#include <pcl/search/kdtree.h>

#include "absl/strings/str_cat.h"
#include "core/procedural_meshes.h"
#include "core/rasterizer.h"

namespace afford {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Normals = pcl::PointCloud<pcl::Normal>;

Cloud::Ptr ToCloud(const std::vector<Eigen::Vector3f>& points) {
  Cloud::Ptr cloud(new Cloud);
  cloud->reserve(points.size());
  for (const auto& p : points) cloud->push_back({p.x(), p.y(), p.z()});
  return cloud;
}

Cloud::Ptr Downsample(const Cloud::Ptr& cloud, double voxel_m) {
  Cloud::Ptr out(new Cloud);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(cloud);
  const float v = static_cast<float>(voxel_m);
  grid.setLeafSize(v, v, v);
  grid.filter(*out);
  return out;
}

// Normals towards the camera at the origin; points whose normal is undefined are dropped.
void NormalsOf(Cloud::Ptr& cloud, Normals::Ptr& normals, double radius_m) {
  normals.reset(new Normals);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> estimation;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  estimation.setInputCloud(cloud);
  estimation.setSearchMethod(tree);
  estimation.setRadiusSearch(radius_m);
  estimation.setViewPoint(0, 0, 0);
  estimation.compute(*normals);
  Cloud::Ptr kept(new Cloud);
  Normals::Ptr kept_normals(new Normals);
  for (size_t i = 0; i < cloud->size(); ++i) {
    const pcl::Normal& n = (*normals)[i];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z)) {
      continue;
    }
    kept->push_back((*cloud)[i]);
    kept_normals->push_back(n);
  }
  cloud = kept;
  normals = kept_normals;
}

std::array<float, 90> RollHistogram(const Cloud::Ptr& cloud, const Normals::Ptr& normals,
                                    const Eigen::Vector3f& centroid) {
  pcl::CRHEstimation<pcl::PointXYZ, pcl::Normal, pcl::Histogram<90>> crh;
  crh.setInputCloud(cloud);
  crh.setInputNormals(normals);
  Eigen::Vector4f c(centroid.x(), centroid.y(), centroid.z(), 1);
  crh.setCentroid(c);
  pcl::PointCloud<pcl::Histogram<90>> out;
  crh.compute(out);
  std::array<float, 90> h{};
  if (!out.empty()) std::copy(out[0].histogram, out[0].histogram + 90, h.begin());
  return h;
}

constexpr std::array<ViewDescriptor, 3> kAllViewDescriptors = {
    ViewDescriptor::kCvfh, ViewDescriptor::kVfh, ViewDescriptor::kEsf};

// The signatures of `kinds` of one partial view (points in its camera frame); the other
// kinds stay empty.
double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::array<std::vector<ViewSignature>, 3> Describe(Cloud::Ptr cloud, const ViewOptions& options,
                                                   const std::vector<ViewDescriptor>& kinds,
                                                   ViewTimings* timings = nullptr) {
  ViewTimings unused;
  ViewTimings& t = timings != nullptr ? *timings : unused;
  auto start = std::chrono::steady_clock::now();
  std::array<std::vector<ViewSignature>, 3> out;
  auto wanted = [&](ViewDescriptor d) {
    return std::find(kinds.begin(), kinds.end(), d) != kinds.end();
  };
  Normals::Ptr normals;
  NormalsOf(cloud, normals, options.normal_radius_m);
  t.normals_s += SecondsSince(start);
  if (cloud->size() < 20) return out;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  Eigen::Vector4f c4;
  pcl::compute3DCentroid(*cloud, c4);
  const Eigen::Vector3f centroid = c4.head<3>();
  Eigen::Vector3f mean_normal = Eigen::Vector3f::Zero();
  for (const auto& n : *normals) mean_normal += Eigen::Vector3f(n.normal_x, n.normal_y, n.normal_z);
  if (mean_normal.norm() > 0) mean_normal.normalize();
  // VFH and ESF describe the whole view: they share its centroid, normal and roll histogram.
  ViewSignature whole;
  whole.centroid = centroid;
  whole.normal = mean_normal;
  if (wanted(ViewDescriptor::kVfh) || wanted(ViewDescriptor::kEsf)) {
    start = std::chrono::steady_clock::now();
    whole.roll_histogram = RollHistogram(cloud, normals, centroid);
    t.crh_s += SecondsSince(start);
  }

  if (wanted(ViewDescriptor::kCvfh)) {  // one histogram per smooth region
    start = std::chrono::steady_clock::now();
    pcl::CVFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> cvfh;
    cvfh.setInputCloud(cloud);
    cvfh.setInputNormals(normals);
    cvfh.setSearchMethod(tree);
    cvfh.setEPSAngleThreshold(static_cast<float>(5.0 / 180 * M_PI));
    cvfh.setCurvatureThreshold(1.0f);
    cvfh.setClusterTolerance(static_cast<float>(options.voxel_m * 3));
    cvfh.setMinPoints(30);
    cvfh.setNormalizeBins(false);
    cvfh.setRadiusNormals(static_cast<float>(options.normal_radius_m));
    pcl::PointCloud<pcl::VFHSignature308> histograms;
    cvfh.compute(histograms);
    std::vector<Eigen::Vector3f, Eigen::aligned_allocator<Eigen::Vector3f>> centroids, region_normals;
    cvfh.getCentroidClusters(centroids);
    cvfh.getCentroidNormalClusters(region_normals);
    for (size_t i = 0; i < histograms.size(); ++i) {
      ViewSignature s;
      s.histogram.assign(histograms[i].histogram, histograms[i].histogram + 308);
      s.centroid = i < centroids.size() ? centroids[i] : centroid;
      s.normal = i < region_normals.size() ? region_normals[i] : mean_normal;
      s.roll_histogram = RollHistogram(cloud, normals, s.centroid);
      out[static_cast<int>(ViewDescriptor::kCvfh)].push_back(std::move(s));
    }
    t.cvfh_s += SecondsSince(start);
  }
  if (wanted(ViewDescriptor::kVfh)) {
    start = std::chrono::steady_clock::now();
    pcl::VFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> vfh;
    vfh.setInputCloud(cloud);
    vfh.setInputNormals(normals);
    vfh.setSearchMethod(tree);
    pcl::PointCloud<pcl::VFHSignature308> histogram;
    vfh.compute(histogram);
    if (!histogram.empty()) {
      ViewSignature s = whole;
      s.histogram.assign(histogram[0].histogram, histogram[0].histogram + 308);
      out[static_cast<int>(ViewDescriptor::kVfh)].push_back(std::move(s));
    }
    t.vfh_s += SecondsSince(start);
  }
  if (wanted(ViewDescriptor::kEsf)) {  // shape functions, no normals
    start = std::chrono::steady_clock::now();
    pcl::ESFEstimation<pcl::PointXYZ, pcl::ESFSignature640> esf;
    esf.setInputCloud(cloud);
    pcl::PointCloud<pcl::ESFSignature640> histogram;
    esf.compute(histogram);
    if (!histogram.empty()) {
      ViewSignature s = whole;
      s.histogram.assign(histogram[0].histogram, histogram[0].histogram + 640);
      out[static_cast<int>(ViewDescriptor::kEsf)].push_back(std::move(s));
    }
    t.esf_s += SecondsSince(start);
  }
  return out;
}

// A camera on `direction` (model frame, unit) looking at `target`.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& target, const Eigen::Vector3d& direction,
                         double distance) {
  const Eigen::Vector3d eye = target + distance * direction;
  const Eigen::Vector3d forward = -direction;
  Eigen::Vector3d helper = std::abs(forward.z()) < 0.9 ? Eigen::Vector3d::UnitZ()
                                                       : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d right = forward.cross(helper).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d model_from_camera;
  model_from_camera.col(0) = right;
  model_from_camera.col(1) = down;
  model_from_camera.col(2) = forward;
  Eigen::Isometry3d camera_from_model = Eigen::Isometry3d::Identity();
  camera_from_model.linear() = model_from_camera.transpose();
  camera_from_model.translation() = -(model_from_camera.transpose() * eye);
  return camera_from_model;
}

double L1(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) d += std::abs(a[i] - b[i]);
  return d;
}

struct Neighbour {
  int model, view, signature;
  double distance;
};

// F-score of the scene points explained by the model view and the view points explained by
// the scene, within `inlier_m`.
double VerificationScore(const Cloud::Ptr& scene, const Cloud::Ptr& model, double inlier_m,
                         double* rmse) {
  if (scene->empty() || model->empty()) return 0;
  pcl::KdTreeFLANN<pcl::PointXYZ> scene_tree, model_tree;
  scene_tree.setInputCloud(scene);
  model_tree.setInputCloud(model);
  std::vector<int> index(1);
  std::vector<float> sq(1);
  const float limit = static_cast<float>(inlier_m * inlier_m);
  int scene_in = 0, model_in = 0;
  double sum = 0;
  for (const auto& p : *scene) {
    if (model_tree.nearestKSearch(p, 1, index, sq) > 0 && sq[0] <= limit) {
      ++scene_in;
      sum += sq[0];
    }
  }
  for (const auto& p : *model) {
    if (scene_tree.nearestKSearch(p, 1, index, sq) > 0 && sq[0] <= limit) ++model_in;
  }
  *rmse = scene_in > 0 ? std::sqrt(sum / scene_in) : std::numeric_limits<double>::infinity();
  const double precision = static_cast<double>(model_in) / model->size();
  const double recall = static_cast<double>(scene_in) / scene->size();
  return precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0;
}

}  // namespace

absl::StatusOr<ViewDescriptor> ParseViewDescriptor(const std::string& name) {
  if (name == "cvfh" || name.empty()) return ViewDescriptor::kCvfh;
  if (name == "vfh") return ViewDescriptor::kVfh;
  if (name == "esf") return ViewDescriptor::kEsf;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown view descriptor '", name, "'; expected cvfh, vfh or esf"));
}

std::string ViewOptionsKey(const ViewOptions& o) {
  return absl::StrCat("views-v1 subdiv=", o.sphere_subdivisions, " dist=", o.min_distance_m,
                      " voxel=", o.voxel_m, " normal=", o.normal_radius_m, " width=",
                      o.render_width_px, " points=", o.max_view_points);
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
  bool Get(T& value) { return GetArray(&value, 1); }
  template <typename T>
  bool GetArray(T* values, size_t count) {
    const size_t size = sizeof(T) * count;
    if (count > bytes_.size() || size > bytes_.size() - at_) return false;
    std::memcpy(values, bytes_.data() + at_, size);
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
    PutArray(out, v.camera_from_model.matrix().data(), 16);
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
  if (!in.GetArray(magic, 4) || std::memcmp(magic, kViewsMagic, 4) != 0) return corrupt("no header");
  if (!in.Get(format) || format != kViewsFormat) return corrupt("unknown format version");
  if (!in.Get(count)) return corrupt("truncated");
  ModelViews out;
  for (uint32_t i = 0; i < count; ++i) {
    ModelView v;
    uint32_t points = 0;
    if (!in.GetArray(v.camera_from_model.matrix().data(), 16) || !in.Get(points)) {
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
  return out;
}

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
  PinholeCamera camera;  // a Kinect's field of view at the render size
  const double scale = options.render_width_px / 640.0;
  camera.width_px = options.render_width_px;
  camera.height_px = static_cast<int>(std::lround(480 * scale));
  camera.fx_px = camera.fy_px = 525 * scale;
  camera.cx_px = (camera.width_px - 1) / 2.0;
  camera.cy_px = (camera.height_px - 1) / 2.0;

  std::vector<std::optional<ModelView>> rendered(sphere.vertices.size());
  std::vector<ViewTimings> per_thread(options.threads);
  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  auto work = [&](int thread) {
    ViewTimings& t = per_thread[thread];
    RenderBuffers buffers;
    for (size_t i = next++; i < sphere.vertices.size(); i = next++) {
      if (stop || (cancelled && cancelled())) {
        stop = true;
        return;
      }
      auto start = std::chrono::steady_clock::now();
      ModelView view;
      view.camera_from_model = LookAt(centre, sphere.vertices[i].normalized(), distance);
      buffers.Reset(camera.width_px, camera.height_px);
      RasterizeMesh(mesh, view.camera_from_model, camera, 0, buffers);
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
      if (points.size() < 50) continue;
      start = std::chrono::steady_clock::now();
      Cloud::Ptr cloud = Downsample(ToCloud(points), options.voxel_m);
      const size_t stride =
          (cloud->size() + options.max_view_points - 1) / std::max(options.max_view_points, 1);
      for (size_t p = 0; p < cloud->size(); p += std::max<size_t>(stride, 1)) {
        view.points.emplace_back((*cloud)[p].x, (*cloud)[p].y, (*cloud)[p].z);
      }
      t.downsample_s += SecondsSince(start);
      view.signatures = Describe(cloud, options, {kAllViewDescriptors.begin(),
                                                  kAllViewDescriptors.end()}, &t);
      rendered[i] = std::move(view);
    }
  };
  std::vector<std::thread> workers;
  for (int i = 1; i < options.threads; ++i) workers.emplace_back(work, i);
  work(0);
  for (std::thread& w : workers) w.join();
  if (stop) return absl::CancelledError("view rendering cancelled");

  ModelViews out;
  for (auto& view : rendered) {
    if (view) out.views.push_back(std::move(*view));
  }
  if (timings != nullptr) {
    for (const ViewTimings& t : per_thread) {
      timings->render_s += t.render_s;
      timings->downsample_s += t.downsample_s;
      timings->normals_s += t.normals_s;
      timings->cvfh_s += t.cvfh_s;
      timings->vfh_s += t.vfh_s;
      timings->esf_s += t.esf_s;
      timings->crh_s += t.crh_s;
    }
  }
  if (out.views.empty()) return absl::InvalidArgumentError("no view of the mesh had enough points");
  return out;
}

absl::StatusOr<std::vector<ObjectHypothesis>> RecognizeClusters(
    const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
    const std::vector<RecognitionModel>& models, const RecognitionOptions& options) {
  const int kind = static_cast<int>(options.descriptor);
  for (const RecognitionModel& m : models) {
    if (m.views == nullptr || m.views->views.empty()) {
      return absl::InvalidArgumentError("a model given for recognition has no rendered views");
    }
  }
  auto check_budget = [&]() -> absl::Status {
    if (options.cancelled && options.cancelled()) {
      return absl::CancelledError("recognition cancelled");
    }
    if (options.deadline && std::chrono::steady_clock::now() > *options.deadline) {
      return absl::DeadlineExceededError("recognition ran out of its deadline");
    }
    return absl::OkStatus();
  };
  std::vector<ObjectHypothesis> out;
  for (size_t c = 0; c < segmentation.clusters.size(); ++c) {
    if (absl::Status s = check_budget(); !s.ok()) return s;
    std::vector<Eigen::Vector3f> points;
    for (int pixel : segmentation.clusters[c]) points.push_back(cloud.points[pixel]);
    Cloud::Ptr scene = Downsample(ToCloud(points), options.views.voxel_m);
    // Only the descriptor asked for: the cluster is described once per request.
    const auto scene_signatures = Describe(scene, options.views, {options.descriptor});
    const std::vector<ViewSignature>& mine = scene_signatures[kind];
    if (mine.empty()) continue;

    ObjectHypothesis best;
    Cloud::Ptr best_view;               // the best hypothesis's view points, in the scene
    Eigen::Matrix4f best_scene_from_view = Eigen::Matrix4f::Identity();
    const ModelView* best_model_view = nullptr;
    for (size_t si = 0; si < mine.size(); ++si) {
      std::vector<Neighbour> neighbours;
      for (size_t m = 0; m < models.size(); ++m) {
        for (size_t v = 0; v < models[m].views->views.size(); ++v) {
          const auto& theirs = models[m].views->views[v].signatures[kind];
          for (size_t ti = 0; ti < theirs.size(); ++ti) {
            neighbours.push_back({static_cast<int>(m), static_cast<int>(v), static_cast<int>(ti),
                                  L1(mine[si].histogram, theirs[ti].histogram)});
          }
        }
      }
      const size_t k = std::min<size_t>(options.k_neighbours, neighbours.size());
      std::partial_sort(neighbours.begin(), neighbours.begin() + k, neighbours.end(),
                        [](const Neighbour& a, const Neighbour& b) { return a.distance < b.distance; });
      for (size_t n = 0; n < k; ++n) {
        if (absl::Status s = check_budget(); !s.ok()) return s;
        const ModelView& view = models[neighbours[n].model].views->views[neighbours[n].view];
        const ViewSignature& theirs = view.signatures[kind][neighbours[n].signature];
        // Roll about the viewing axis from the CRHs; the view's centroid onto the cluster's.
        pcl::PointCloud<pcl::Histogram<90>> crh_scene(1, 1), crh_view(1, 1);
        std::copy(mine[si].roll_histogram.begin(), mine[si].roll_histogram.end(),
                  crh_scene[0].histogram);
        std::copy(theirs.roll_histogram.begin(), theirs.roll_histogram.end(), crh_view[0].histogram);
        Cloud::Ptr view_cloud = ToCloud(view.points);
        pcl::CRHAlignment<pcl::PointXYZ, 90> alignment;
        // Roll and centroids only: CRHAlignment keeps the views but aligns from the histograms.
        alignment.setInputAndTargetView(scene, view_cloud);
        Eigen::Vector3f c_scene = mine[si].centroid, c_view = theirs.centroid;
        alignment.setInputAndTargetCentroids(c_scene, c_view);
        alignment.align(crh_scene, crh_view);
        std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> rolls;
        alignment.getTransforms(rolls);  // cluster -> view: inverted below
        for (Eigen::Matrix4f& r : rolls) r = Eigen::Matrix4f(r.inverse());
        if (rolls.empty()) {
          Eigen::Matrix4f shift = Eigen::Matrix4f::Identity();
          shift.topRightCorner<3, 1>() = c_scene - c_view;
          rolls.push_back(shift);
        }
        for (const Eigen::Matrix4f& roll : rolls) {
          Cloud::Ptr moved(new Cloud);
          pcl::transformPointCloud(*view_cloud, *moved, roll);
          pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
          icp.setInputSource(moved);
          icp.setInputTarget(scene);
          icp.setMaximumIterations(options.icp_iterations);
          icp.setMaxCorrespondenceDistance(0.02);
          icp.setTransformationEpsilon(1e-8);
          Cloud aligned;
          icp.align(aligned);
          if (!icp.hasConverged()) continue;
          const Eigen::Matrix4f scene_from_view = icp.getFinalTransformation() * roll;
          Cloud::Ptr final_view(new Cloud);
          pcl::transformPointCloud(*view_cloud, *final_view, scene_from_view);
          double rmse = 0;
          const double score = VerificationScore(scene, final_view, options.inlier_distance_m, &rmse);
          if (score > best.score) {
            best.score = score;
            best.rmse_m = rmse;
            best.model = neighbours[n].model;
            best.cluster = static_cast<int>(c);
            Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
            t.matrix() = scene_from_view.cast<double>();
            best.camera_from_object = t * view.camera_from_model;
            best_view = final_view;
            best_scene_from_view = scene_from_view;
            best_model_view = &view;
          }
        }
      }
    }
    // Objects on a table rest in stable poses: try the best hypothesis set down in the nearest
    // ones (turned about the cluster's centroid so the pose's up meets the table normal).
    if (best_view != nullptr && !models[best.model].stable_ups.empty()) {
      const Eigen::Vector3d normal = segmentation.plane.normal.cast<double>();
      Eigen::Vector4f c4;
      pcl::compute3DCentroid(*best_view, c4);
      const Eigen::Vector3d pivot = c4.head<3>().cast<double>();
      std::vector<std::pair<double, Eigen::Vector3d>> candidates;
      for (const Eigen::Vector3d& up : models[best.model].stable_ups) {
        const Eigen::Vector3d seen = best.camera_from_object.linear() * up.normalized();
        const double angle = std::acos(std::clamp(seen.dot(normal), -1.0, 1.0));
        if (angle < 45.0 * M_PI / 180) candidates.emplace_back(angle, seen);
      }
      std::sort(candidates.begin(), candidates.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      if (candidates.size() > 3) candidates.resize(3);
      const double physical_slack = 0.03;
      // A frame with z along the table normal (origin at the camera).
      Eigen::Matrix4f table_from_camera = Eigen::Matrix4f::Identity();
      table_from_camera.topLeftCorner<3, 3>() =
          Eigen::Quaternionf::FromTwoVectors(segmentation.plane.normal, Eigen::Vector3f::UnitZ())
              .toRotationMatrix();
      ObjectHypothesis settled = best;
      settled.score = -1;
      for (const auto& [angle, seen] : candidates) {
        if (absl::Status s = check_budget(); !s.ok()) return s;
        Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
        turn.linear() = Eigen::Quaterniond::FromTwoVectors(seen, normal).toRotationMatrix();
        turn.translation() = pivot - turn.linear() * pivot;
        // Refine in the table's frame with ICP restricted to the plane (x, y and yaw), so the
        // object stays in the stable pose it was set down in (a round body would otherwise
        // roll off it under ICP).
        const Eigen::Matrix4f start = turn.matrix().cast<float>() * best_scene_from_view;
        Cloud::Ptr view_cloud = ToCloud(best_model_view->points);
        Cloud::Ptr moved(new Cloud), scene_on_table(new Cloud);
        pcl::transformPointCloud(*view_cloud, *moved, table_from_camera * start);
        pcl::transformPointCloud(*scene, *scene_on_table, table_from_camera);
        pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
        icp.setTransformationEstimation(
            pcl::make_shared<pcl::registration::TransformationEstimation2D<pcl::PointXYZ,
                                                                           pcl::PointXYZ>>());
        icp.setInputSource(moved);
        icp.setInputTarget(scene_on_table);
        icp.setMaximumIterations(options.icp_iterations);
        icp.setMaxCorrespondenceDistance(0.01);
        Cloud aligned;
        icp.align(aligned);
        if (!icp.hasConverged()) continue;
        const Eigen::Matrix4f scene_from_view =
            table_from_camera.inverse() * icp.getFinalTransformation() * table_from_camera * start;
        Cloud::Ptr final_view(new Cloud);
        pcl::transformPointCloud(*view_cloud, *final_view, scene_from_view);
        double rmse = 0;
        const double score = VerificationScore(scene, final_view, options.inlier_distance_m, &rmse);
        if (score > settled.score) {
          settled.score = score;
          settled.rmse_m = rmse;
          Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
          t.matrix() = scene_from_view.cast<double>();
          settled.camera_from_object = t * best_model_view->camera_from_model;
        }
      }
      if (settled.score >= best.score - physical_slack) best = settled;
    }
    if (best.model >= 0 && best.score >= options.min_score) out.push_back(best);
  }
  std::sort(out.begin(), out.end(),
            [](const ObjectHypothesis& a, const ObjectHypothesis& b) { return a.score > b.score; });
  return out;
}

std::optional<int> MatchStablePose(const Eigen::Isometry3d& camera_from_object,
                                   const Eigen::Vector3f& table_normal_in_camera,
                                   const std::vector<Eigen::Vector3d>& stable_ups_in_model,
                                   double max_angle_deg) {
  const Eigen::Vector3d up_in_model =
      (camera_from_object.linear().transpose() * table_normal_in_camera.cast<double>()).normalized();
  std::optional<int> best;
  double best_angle = max_angle_deg;
  for (size_t i = 0; i < stable_ups_in_model.size(); ++i) {
    const double c = std::clamp(stable_ups_in_model[i].normalized().dot(up_in_model), -1.0, 1.0);
    const double angle = std::acos(c) * 180 / M_PI;
    if (angle <= best_angle) {
      best_angle = angle;
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace afford
