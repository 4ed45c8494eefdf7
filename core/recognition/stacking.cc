#include "core/recognition/stacking.h"

#include <algorithm>
#include <cmath>

#include "core/geometry/nearest_points.h"
#include "core/recognition/model_measures.h"

namespace afford::recognition_internal {
namespace {

// The q-quantile of `values` (q in [0, 1]), reordering them; 0 for none.
float Quantile(std::vector<float>& values, double q) {
  if (values.empty()) return 0;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

// Across the camera's view, in the plane whose normal is `up`: the camera's x axis, or any
// when the camera looks straight along it.
Eigen::Vector3f AcrossTheView(const Eigen::Vector3f& up) {
  const Eigen::Vector3f across = Eigen::Vector3f::UnitX() - up * up.x();
  return across.norm() > 1e-3f ? Eigen::Vector3f(across.normalized()) : up.unitOrthogonal();
}

// The outline's two edges along `across` (the 2nd and the 98th percentile).
std::pair<float, float> EdgesAcross(const std::vector<Eigen::Vector3f>& points,
                                    const Eigen::Vector3f& across) {
  std::vector<float> along;
  along.reserve(points.size());
  for (const Eigen::Vector3f& p : points) along.push_back(across.dot(p));
  const float high = Quantile(along, 0.98);
  return {Quantile(along, 0.02), high};
}

}  // namespace

std::optional<float> StackingHeight(const OrganizedCloud& cloud, const std::vector<int>& pixels,
                                    const TablePlane& support, float distance_scale,
                                    const StackingOptions& options) {
  if (pixels.empty() || options.slice_m <= 0) return {};
  const Eigen::Vector3f across = AcrossTheView(support.normal);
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
  // Per slice its outline's two edges across the view; none with too few pixels.
  std::vector<std::optional<std::pair<float, float>>> edges(static_cast<size_t>(slices));
  for (int s = 0; s < slices; ++s) {
    std::vector<float>& a = along[static_cast<size_t>(s)];
    if (static_cast<int>(a.size()) < options.min_slice_pixels) continue;
    const float high = Quantile(a, 0.98);
    edges[static_cast<size_t>(s)] = std::make_pair(Quantile(a, 0.02), high);
  }
  // The median edges of the slices [from, to) that have them.
  auto median_edges = [&](int from, int to) -> std::optional<std::pair<float, float>> {
    std::vector<float> low, high;
    for (int s = std::max(from, 0); s < std::min(to, slices); ++s) {
      if (!edges[static_cast<size_t>(s)]) continue;
      low.push_back(edges[static_cast<size_t>(s)]->first);
      high.push_back(edges[static_cast<size_t>(s)]->second);
    }
    if (low.empty()) return std::nullopt;
    return std::make_pair(Quantile(low, 0.5), Quantile(high, 0.5));
  };
  const int window = std::max(1, static_cast<int>(std::lround(options.window_m / options.slice_m)));
  const int margin = static_cast<int>(std::ceil(options.margin_m / options.slice_m));
  const float shift = static_cast<float>(options.min_edge_shift_m) * distance_scale;
  // The largest step; the lowest of equal ones.
  int best_boundary = -1;
  float best_size = 0;
  for (int b = margin; b <= slices - margin; ++b) {
    const auto below = median_edges(b - window, b);
    const auto above = median_edges(b, b + window);
    if (!below || !above) continue;
    // Both edges move where one object stands on another; beside a taller one, a shorter
    // object's top leaves the taller one's edge straight.
    if (std::abs(above->first - below->first) < shift ||
        std::abs(above->second - below->second) < shift)
      continue;
    const float width_below = below->second - below->first;
    const float width_above = above->second - above->first;
    const float size = std::abs(width_above - width_below);
    if (size < options.min_step_m * distance_scale ||
        size < options.min_step_share * std::max(width_above, width_below) || size <= best_size)
      continue;
    best_boundary = b;  // the slice the upper object starts in
    best_size = size;
  }
  if (best_boundary < 0) return {};
  return static_cast<float>(best_boundary * options.slice_m);
}

std::optional<float> StackingHeightBySize(const std::vector<Eigen::Vector3f>& points,
                                          const TablePlane& support, const PoseSizes& sizes,
                                          float distance_scale, double noise,
                                          const StackingOptions& options) {
  // The sizes are quantiles: 2000 points measure them as well as the cluster's 10,000.
  constexpr size_t kMostPoints = 2000;
  const std::vector<Eigen::Vector3f> sample = Subsample(points, kMostPoints);
  std::vector<float> heights;
  heights.reserve(sample.size());
  for (const Eigen::Vector3f& p : sample) heights.push_back(support.SignedDistance(p));
  std::vector<float> sorted = heights;
  const double top = Quantile(sorted, 0.98);
  const Eigen::Vector3f across = AcrossTheView(support.normal);
  // Each model's height in each searched pose, once within half a slice.
  std::vector<double> cuts;
  for (size_t m = 0; m < sizes.frame().models().size(); ++m) {
    for (const StandingSize& size : sizes.Of(static_cast<int>(m))) {
      if (size.height_m >= options.margin_m && size.height_m <= top - options.margin_m)
        cuts.push_back(size.height_m);
    }
  }
  std::sort(cuts.begin(), cuts.end());
  std::optional<float> best;
  double best_mismatch = 0;
  double last = -1;
  std::vector<Eigen::Vector3f> lower, upper;
  for (const double cut : cuts) {
    if (cut - last < options.slice_m / 2) continue;
    last = cut;
    lower.clear();
    upper.clear();
    for (size_t i = 0; i < sample.size(); ++i)
      (heights[i] < cut ? lower : upper).push_back(sample[i]);
    if (lower.empty() || upper.empty()) continue;
    TablePlane above = support;
    above.offset_m -= cut;
    // Without a step one stands on the other as wide: across the view both edges of the
    // outline stay within less than a step (objects side by side, or a body tapering to a
    // neck, move them more).
    const auto [below_low, below_high] = EdgesAcross(lower, across);
    const auto [above_low, above_high] = EdgesAcross(upper, across);
    const double wider = std::max(below_high - below_low, above_high - above_low);
    const double step =
        std::max(options.min_step_m * distance_scale, options.min_step_share * wider);
    if (std::abs(below_low - above_low) >= step || std::abs(below_high - above_high) >= step)
      continue;
    const StandingSize below_size = SizeOnSupport(lower, support);
    const StandingSize above_size = SizeOnSupport(upper, above);
    const std::vector<SizeFit> below_fits = ModelsOfSize(sizes, below_size, noise, 1);
    if (below_fits.empty()) continue;
    const std::vector<SizeFit> above_fits = ModelsOfSize(sizes, above_size, noise, 1);
    if (above_fits.empty()) continue;
    const double mismatch = below_fits[0].mismatch + above_fits[0].mismatch;
    if (!best || mismatch < best_mismatch) {
      best = static_cast<float>(cut);
      best_mismatch = mismatch;
    }
  }
  return best;
}

}  // namespace afford::recognition_internal
