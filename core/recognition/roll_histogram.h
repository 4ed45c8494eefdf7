#pragma once
// Internal to core/recognition: the camera roll histogram (CRH, Aldoma et al. 2011) of a view,
// as PCL 1.13's CRHEstimation computes it, bit for bit. PCL's allocates an FFT plan on every
// call and never frees it (about 1.2 KB a view described: every view rendered and every
// cluster of every frame); this one frees it.

#include <Eigen/Geometry>
#include <array>

#include "core/recognition/pcl_cloud.h"

namespace afford::recognition_internal {

// The view's normals turned so that the direction from `centroid` to the camera is the z
// axis, binned by their angle about it in 4-degree bins (weight: their length across z),
// normalised to sum 1, and stored as the real FFT of those 90 bins: r0, r1, i1, ..., r44,
// i44, r45.
std::array<float, 90> CameraRollHistogram(const Normals& normals, const Eigen::Vector3f& centroid);

}  // namespace afford::recognition_internal
