#include "core/recognition/stacking.h"

#include <algorithm>
#include <cmath>

namespace afford::recognition_internal {
namespace {

// The q-quantile of `values` (q in [0, 1]), reordering them; 0 for none.
float Quantile(std::vector<float>& values, double q) {
  if (values.empty()) return 0;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

}  // namespace

std::vector<float> StackingHeights(const OrganizedCloud& cloud, const std::vector<int>& pixels,
                                   const TablePlane& support, float distance_scale,
                                   const StackingOptions& options) {
  if (pixels.empty() || options.slice_m <= 0) return {};
  const Eigen::Vector3f& up = support.normal;
  // Across the camera's view, in the support's plane: the camera's x axis, or any when the
  // camera looks straight along it.
  Eigen::Vector3f across = Eigen::Vector3f::UnitX() - up * up.x();
  across = across.norm() > 1e-3f ? across.normalized() : up.unitOrthogonal();
  std::vector<float> heights;
  heights.reserve(pixels.size());
  for (const int pixel : pixels) heights.push_back(support.SignedDistance(cloud.points[pixel]));
  std::vector<float> sorted = heights;
  const float top = Quantile(sorted, 0.98);
  const int slices = static_cast<int>(std::ceil(top / options.slice_m));
  if (slices <= 0 || slices > 1000) return {};
  std::vector<std::vector<float>> along(static_cast<size_t>(slices));
  for (size_t i = 0; i < pixels.size(); ++i) {
    const int s = static_cast<int>(std::floor(heights[i] / options.slice_m));
    if (s < 0 || s >= slices) continue;
    along[static_cast<size_t>(s)].push_back(across.dot(cloud.points[pixels[i]]));
  }
  std::vector<float> width(static_cast<size_t>(slices), -1);  // -1: too few pixels
  for (int s = 0; s < slices; ++s) {
    std::vector<float>& a = along[static_cast<size_t>(s)];
    if (static_cast<int>(a.size()) < options.min_slice_pixels) continue;
    const float high = Quantile(a, 0.95);
    width[static_cast<size_t>(s)] = high - Quantile(a, 0.05);
  }
  // The median width of the slices [from, to) that have one; -1 when none does.
  auto median_width = [&](int from, int to) {
    std::vector<float> w;
    for (int s = std::max(from, 0); s < std::min(to, slices); ++s) {
      if (width[static_cast<size_t>(s)] >= 0) w.push_back(width[static_cast<size_t>(s)]);
    }
    return w.empty() ? -1.0f : Quantile(w, 0.5);
  };
  const int window = std::max(1, static_cast<int>(std::lround(options.window_m / options.slice_m)));
  const int margin = static_cast<int>(std::ceil(options.margin_m / options.slice_m));
  struct Step {
    int boundary;  // the slice the upper object starts in
    float size;
  };
  std::vector<Step> steps;
  for (int b = margin; b <= slices - margin; ++b) {
    const float below = median_width(b - window, b);
    const float above = median_width(b, b + window);
    if (below < 0 || above < 0) continue;
    const float size = std::abs(above - below);
    if (size < options.min_step_m * distance_scale ||
        size < options.min_step_share * std::max(above, below))
      continue;
    steps.push_back({b, size});
  }
  // The largest steps, each the largest within a window of it.
  std::sort(steps.begin(), steps.end(), [](const Step& a, const Step& b) {
    return a.size != b.size ? a.size > b.size : a.boundary < b.boundary;
  });
  std::vector<float> out;
  std::vector<int> taken;
  for (const Step& step : steps) {
    if (static_cast<int>(out.size()) >= options.most) break;
    const bool near_taken = std::any_of(
        taken.begin(), taken.end(), [&](int b) { return std::abs(b - step.boundary) < window; });
    if (near_taken) continue;
    taken.push_back(step.boundary);
    out.push_back(static_cast<float>(step.boundary * options.slice_m));
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace afford::recognition_internal
