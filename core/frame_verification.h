#pragma once
// Hypothesis verification against the frame itself: a model placed in the scene must not only
// lie near the cluster's points, it must also not stand where the camera sees through it.
// The model's surface visible from the camera is projected into the depth image; a model point
// the sensor saw (the depth there matches) supports the hypothesis, a point in front of what
// the sensor saw violates free space (a bottle's neck where the table shows behind it, a mug's
// handle on the side the camera sees without one), and a point behind what the sensor saw is
// occluded and says nothing. The score is the F-score of that precision and the share of
// cluster points the model explains.

#include <vector>

#include <Eigen/Geometry>

#include "core/depth_frame.h"
#include "core/point_alignment.h"

namespace afford {

struct FrameVerificationOptions {
  double inlier_m = 0.008;  // a cluster point is explained by a model point this near
  // A projected model point matches the sensor's depth within this at 1 m; the tolerance grows
  // with the square of the depth, as a structured-light sensor's noise does.
  double depth_tolerance_at_1m = 0.01;
  int window_px = 1;  // the depth is compared over (2w + 1)^2 pixels: silhouettes are fuzzy
  int max_recall_points = 800;  // recall is estimated on at most this many cluster points
};

struct FrameVerification {
  double score = 0;      // F-score of precision and recall
  double precision = 0;  // supported / (supported + violated)
  double recall = 0;     // cluster points explained / cluster points
  double rmse_m = 0;     // of the explained cluster points
  int supported = 0, violated = 0, occluded = 0;
};

// `visible_model`: the model's surface seen from the camera, in the camera frame. `cluster`:
// the object's points. The cloud's camera must be known (fx_px > 0).
FrameVerification VerifyInFrame(const OrganizedCloud& cloud, const NearestPoints& cluster,
                                const std::vector<Eigen::Vector3f>& visible_model,
                                const FrameVerificationOptions& options = {});

}  // namespace afford
