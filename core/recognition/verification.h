#pragma once
// Hypothesis verification against the frame itself: a model placed in the scene must not only
// lie near the cluster's points, it must also not stand where the camera sees through it.
// The model's surface visible from the camera is projected into the depth image; a model point
// the sensor saw (the depth there matches) supports the hypothesis, a point in front of what
// the sensor saw violates free space (a bottle's neck where the table shows behind it, a mug's
// handle on the side the camera sees without one), and a point behind what the sensor saw is
// occluded and says nothing. The score is the F-score of that precision and the share of
// cluster points the model explains.

#include <Eigen/Geometry>
#include <vector>

#include "core/frames/depth_frame.h"
#include "core/geometry/nearest_points.h"

namespace afford {

struct Verification {
  double score = 0;      // F-score of scene points explained and model points explaining
  double rmse_m = 0;     // of the explained scene points
  double precision = 0;  // share of the model's points the scene confirms
  double recall = 0;     // share of the scene's points the model explains
};

// The F-score (harmonic mean) of a precision and a recall; 0 when both are.
inline double FScore(double precision, double recall) {
  return precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0;
}

// Of a cloud against the cluster alone (no camera): `model` points already in the scene frame.
Verification VerifyAlignment(const NearestPoints& scene, const std::vector<Eigen::Vector3f>& model,
                             double inlier_m);

struct FrameVerificationOptions {
  double inlier_m = 0.008;  // a cluster point is explained by a model point this near
  // A projected model point matches the sensor's depth within this at 1 m; the tolerance grows
  // with the square of the depth, as a structured-light sensor's noise does.
  double depth_tolerance_at_1m = 0.01;
  int window_px = 1;  // the depth is compared over (2w + 1)^2 pixels: silhouettes are fuzzy
  int max_recall_points = 800;  // recall is estimated on at most this many cluster points
  // False: rmse_m is left 0, and the explained points are only counted, each query stopping at
  // the first model point within inlier_m (recognition verifies many poses and measures only
  // its answers' rmse, with ExplainedRmse).
  bool rmse = true;
};

struct FrameVerification {
  double score = 0;      // F-score of precision and recall
  double precision = 0;  // supported / (supported + violated)
  double recall = 0;     // cluster points explained / cluster points
  double rmse_m = 0;     // of the explained cluster points
  int supported = 0, violated = 0, occluded = 0;
  int on_support = 0;  // seen only where the frame shows a supporting surface
  int elsewhere = 0;   // seen only on pixels that are not the object's (see OwnPixels)
};

// `visible_model`: the model's surface seen from the camera, in the camera frame. `cluster`:
// the object's points. The cloud's camera must be known (fx_px > 0).
// The surface the object stands on. A model point more than `min_height_m` below it violates
// it (the surface hides such a point from the camera, but nothing can be there), and one more
// than that above it which the frame sees only on a supporting surface counts against the
// model too: a model half sunk in the floor is otherwise confirmed or hidden by the floor (at
// 2 m the depth tolerance is 4 cm). The object's own lowest points are judged as before.
struct SupportSurface {
  const std::vector<uint8_t>* pixels = nullptr;       // per pixel: non-zero on a supporting surface
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();  // towards the camera
  float offset_m = 0;                                 // normal . p + offset = 0 on it
  float min_height_m = 0.02f;
};

// Which pixels are the object's. A model point whose depth the frame sees only on pixels that
// are not (another object, an unclustered surface) counts against the model: at 2 m the depth
// tolerance is 4 cm, and a small model laid on a fragment of furniture was otherwise confirmed
// by the furniture around the fragment.
struct OwnPixels {
  const std::vector<int>* piece_of = nullptr;  // per pixel: the piece it belongs to, or -1
  int piece = -1;                              // the object's
};

FrameVerification VerifyInFrame(const OrganizedCloud& cloud, const NearestPoints& cluster,
                                const std::vector<Eigen::Vector3f>& visible_model,
                                const FrameVerificationOptions& options = {},
                                const SupportSurface* support = nullptr,
                                const OwnPixels* own = nullptr);

// VerifyInFrame's rmse_m (with options.rmse) alone: the RMS distance from the cluster points
// it asks that a visible model point explains to their nearest one.
double ExplainedRmse(const NearestPoints& cluster,
                     const std::vector<Eigen::Vector3f>& visible_model,
                     const FrameVerificationOptions& options = {});

// How far the cluster's measured size is from the size of the model's surface seen in the same
// pose: the largest, over the axes of the cluster's box on the support (`up`), of
// |log((cluster extent + 1 cm) / (model extent + 1 cm))|, each extent from the 2nd to the 98th
// percentile of the points along the axis. 0 for a model of exactly the object's size; a
// potted-meat can (10 x 5.7 x 8.4 cm) fitted with a soup can (6.6 x 10.2 cm) gives about 0.37,
// from its length. Large when either set is empty.
// The model points the frame could have shown: inside the image, where the sensor has a depth
// that is not in front of the point by more than the depth tolerance (another object, or a
// nearer part of the scene, hides the others). A cluster cut by an occluder or the image
// border is compared with what the camera could see of the model, not with all of it.
std::vector<Eigen::Vector3f> UnoccludedInFrame(const OrganizedCloud& cloud,
                                               const std::vector<Eigen::Vector3f>& visible_model,
                                               const FrameVerificationOptions& options = {});

double ExtentsMismatch(const std::vector<Eigen::Vector3f>& cluster,
                       const std::vector<Eigen::Vector3f>& visible_model,
                       const Eigen::Vector3f& up);

// The scale by which the model's seen surface, grown or shrunk about its centre (and moved,
// not turned), fits the cluster's points best: 1 for the object's own model, within how far a
// made object differs from its mesh. Correspondences are each cluster point's nearest surface
// point within `max_distance_m`, found anew after each step until they repeat (at most 20
// steps); 1 when fewer than 20 points correspond. The noisier the points, the wider a right model's
// reading spreads: on renders of the seven YCB objects alone 1-1.7 m away, at most 4.6% off with a
// Kinect's noise, and 6% of them beyond 6% with a RealSense's (docs/confidence.md, "The size
// check").
double FittedScale(const std::vector<Eigen::Vector3f>& cluster,
                   const std::vector<Eigen::Vector3f>& seen_model, float max_distance_m);
// How far apart a cluster point and the model's surface may be to pair in FittedScale, at 1 m
// (times the depth noise's distance scale): beyond a 10% size error of a 30 cm object's rim.
inline constexpr double kFittedScaleReachAt1mM = 0.03;

}  // namespace afford
