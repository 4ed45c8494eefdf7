#pragma once
// A model as recognition sees it (paper 000 §IV-A): rendered from viewpoints on a tessellated
// sphere by the project's own rasteriser, each view's partial cloud kept and described. Also
// the stored form of the views, and which view the camera sees a placed model from.

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"
#include "core/recognition/symmetry.h"
#include "core/recognition/view_descriptors.h"
#include "core/stable_poses/pose_groups.h"

namespace afford {

struct ViewOptions {
  int sphere_subdivisions = 2;  // icosahedron vertices: 12 (0), 42 (1), 162 (2) viewpoints
  double min_distance_m = 0.8;  // camera distance: at least this, and 2.5 bounding radii
  double voxel_m = 0.006;       // views and clusters are downsampled to this grid
  double normal_radius_m = 0.015;
  // Views are rendered at this size with a Kinect's field of view (f = 525 at 640 px): at
  // 320 px a pixel spans 3 mm at 0.8 m, finer than the voxel grid, at a quarter of the work.
  int render_width_px = 320;
  int threads = 2;  // views are rendered and described in parallel
  // Each view keeps at most this many of its points for ICP and verification (ThinEvenly).
  int max_view_points = 1000;
};

// At most `max_points` of `points` (already on a `voxel_m` grid), spread evenly over the
// surface: per cell of the finest coarser grid that leaves few enough, the point nearest the
// cell's mean. Every surface point is then within about one cell of a kept one, so a kept
// point explains the frame's points within ModelViews::spacing_m of it (every k-th point of
// the grid's list, which runs along one axis, would leave rows several cells apart however
// small the median spacing).
std::vector<Eigen::Vector3f> ThinEvenly(const std::vector<Eigen::Vector3f>& points, double voxel_m,
                                        int max_points);

// Names every option that changes the views (not `threads`) and the algorithm's version:
// stored views made with another key are stale.
std::string ViewOptionsKey(const ViewOptions& options);

// One rendered view: its points in the render camera's frame and its signatures.
struct ModelView {
  Eigen::Isometry3d view_from_model = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3f> points;  // view frame, downsampled
  ViewSignatures signatures;
};

struct ModelViews {
  std::vector<ModelView> views;
  // Made from the views by IndexModelViews (RenderModelViews and DeserializeModelViews call it;
  // not stored). Matching pools the signatures itself when the index is missing or stale.
  std::array<PooledSignatures, 3> pooled;  // by ViewDescriptor
  RoundAxes round;                         // none when not indexed
  // How far apart the views' kept points lie (the median distance of a point to its nearest
  // neighbour in its view, median over views): a surface point of the model is about this far
  // from the nearest kept point, however exactly the model is placed. 0 when not indexed.
  float spacing_m = 0;
};

void IndexModelViews(ModelViews& views);

// The pooled rows of one kind, or nothing when its histograms are not all of one size (rows
// must be); whether `index` is that of the views.
PooledSignatures PoolSignatures(const ModelViews& views, int kind);
bool IndexesSignatures(const PooledSignatures& index, const ModelViews& views, int kind);

// FindRoundAxes on the views' points (up to 100 of each) in the model frame: every side, seen
// from 162 directions, densely.
RoundAxes FindRoundAxes(const std::vector<ModelView>& views, double tolerance_m = 0.003);

// ModelViews::spacing_m of these views.
float PointSpacing(const std::vector<ModelView>& views);

// A compact little-endian binary form, for the database. DATA_LOSS for bytes that are not one.
std::string SerializeModelViews(const ModelViews& views);
absl::StatusOr<ModelViews> DeserializeModelViews(std::string_view bytes);

// CANCELLED as soon as `cancelled` (polled between views) says so.
absl::StatusOr<ModelViews> RenderModelViews(const TriangleMesh& mesh,
                                            const ViewOptions& options = {},
                                            ViewTimings* timings = nullptr,
                                            const std::function<bool()>& cancelled = {});

// Where each view's camera looks from (unit directions in the model frame) and the point all
// of them look at: to find the view nearest to how the camera sees a placed model.
struct ViewDirections {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> directions;
};
ViewDirections DirectionsOf(const ModelViews& views);

// The view taken from nearest the direction the camera sees the model from at
// `camera_from_object`.
size_t NearestView(const ViewDirections& directions, const Eigen::Isometry3d& camera_from_object);

// The model's surface as the camera sees it with the model at `camera_from_object`: the points
// of the nearest view, moved into the camera frame.
std::vector<Eigen::Vector3f> VisibleSurface(const ModelViews& views,
                                            const ViewDirections& directions,
                                            const Eigen::Isometry3d& camera_from_object);

struct ModelMeasures;  // model_measures.h

// A model given to recognition.
struct RecognitionModel {
  const ModelViews* views = nullptr;
  // The model's stable poses' up vectors (model frame). When given, each cluster's best
  // hypothesis is also tried set down in the nearest stable poses on the table plane (ICP
  // again); a physically consistent pose wins unless it explains the cluster clearly worse.
  std::vector<Eigen::Vector3d> stable_ups{};
  std::vector<double> stable_probabilities{};  // per stable pose, as stable_ups (may be empty)
  // GroupStablePoses of the two above; when not given, grouped in each frame that needs it.
  std::shared_ptr<const std::vector<StablePoseGroup>> stable_pose_groups{};
  // MeasureModel of this model (model_measures.h); when not given, measured in each frame
  // that needs it.
  std::shared_ptr<const ModelMeasures> measures{};
};

}  // namespace afford
