#include "core/recognition/roll_histogram.h"

#include <pcl/common/fft/kiss_fftr.h>

#include <cmath>
#include <vector>

namespace afford::recognition_internal {

std::array<float, 90> CameraRollHistogram(const Normals& normals, const Eigen::Vector3f& centroid) {
  constexpr int kBins = 90;
  constexpr int kBinDegrees = 360 / kBins;
  // The rotation that takes the centroid's line of sight onto z, as CRHEstimation builds it.
  Eigen::Vector3f plane_normal = -centroid;
  plane_normal.normalize();
  Eigen::Vector3f axis = plane_normal.cross(Eigen::Vector3f::UnitZ());
  const double rotation = -std::asin(axis.norm());
  axis.normalize();
  const Eigen::Matrix4f turn =
      Eigen::Affine3f(Eigen::AngleAxisf(static_cast<float>(rotation), axis)).matrix();

  std::vector<kiss_fft_scalar> spatial(kBins, 0.0f);
  float sum_w = 0;
  for (const pcl::Normal& n : normals) {
    // PCL's SSE transform: x * column 0 + (y * column 1 + z * column 2), in floats.
    const float x = n.normal_x * turn(0, 0) + (n.normal_y * turn(0, 1) + n.normal_z * turn(0, 2));
    const float y = n.normal_x * turn(1, 0) + (n.normal_y * turn(1, 1) + n.normal_z * turn(1, 2));
    const int bin =
        static_cast<int>((((std::atan2(y, x) + M_PI) * 180 / M_PI) / kBinDegrees)) % kBins;
    const float w = std::sqrt(y * y + x * x);
    sum_w += w;
    spatial[bin] += w;
  }
  for (kiss_fft_scalar& v : spatial) v /= sum_w;

  std::vector<kiss_fft_cpx> spectrum(kBins / 2 + 1);
  const kiss_fftr_cfg plan = kiss_fftr_alloc(kBins, 0, nullptr, nullptr);
  kiss_fftr(plan, spatial.data(), spectrum.data());
  kiss_fftr_free(plan);
  // CRHEstimation divides by the DC term in place, so only the DC term itself changes (to 1);
  // the rest are divided by that 1. Kept as it is: the stored views were described so.
  for (kiss_fft_cpx& c : spectrum) {
    c.r /= spectrum[0].r;
    c.i /= spectrum[0].r;
  }
  std::array<float, 90> out{};
  out[0] = spectrum[0].r;
  for (int i = 1, k = 1; i < kBins / 2; ++i, k += 2) {
    out[k] = spectrum[i].r;
    out[k + 1] = spectrum[i].i;
  }
  out[kBins - 1] = spectrum[kBins / 2].r;
  return out;
}

}  // namespace afford::recognition_internal
