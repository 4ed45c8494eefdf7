#include "core/recognition/colour_check.h"

#include <algorithm>
#include <cmath>

#include "core/render/rasterizer.h"

namespace afford {
namespace {

// Chromaticity (r, g) of a colour and its brightness, (r + g + b) / 765.
struct Chroma {
  double r = 0, g = 0, brightness = 0;
};

Chroma ChromaOf(double r, double g, double b) {
  const double sum = r + g + b;
  if (sum <= 0) return {};
  return {r / sum, g / sum, sum / 765.0};
}

// The colour at `q` (model frame, on face `f` or near it) between the face's corners'.
Rgb Interpolated(const TriangleMesh& mesh, const std::vector<Rgb>& colours, int f,
                 const Eigen::Vector3d& q) {
  const Eigen::Vector3i& face = mesh.faces[f];
  const Eigen::Vector3d a = mesh.vertices[face[0]], b = mesh.vertices[face[1]],
                        c = mesh.vertices[face[2]];
  // Barycentric coordinates of q's projection onto the face's plane, clamped into the face.
  const Eigen::Vector3d ab = b - a, ac = c - a, aq = q - a;
  const double d00 = ab.dot(ab), d01 = ab.dot(ac), d11 = ac.dot(ac);
  const double d20 = aq.dot(ab), d21 = aq.dot(ac);
  const double det = d00 * d11 - d01 * d01;
  double v = det > 0 ? (d11 * d20 - d01 * d21) / det : 1.0 / 3;
  double w = det > 0 ? (d00 * d21 - d01 * d20) / det : 1.0 / 3;
  v = std::clamp(v, 0.0, 1.0);
  w = std::clamp(w, 0.0, 1.0 - v);
  const double u = 1 - v - w;
  auto mix = [&](uint8_t ca, uint8_t cb, uint8_t cc) {
    return static_cast<uint8_t>(std::clamp(std::lround(u * ca + v * cb + w * cc), 0L, 255L));
  };
  const Rgb& x = colours[face[0]];
  const Rgb& y = colours[face[1]];
  const Rgb& z = colours[face[2]];
  return {mix(x.r, y.r, z.r), mix(x.g, y.g, z.g), mix(x.b, y.b, z.b)};
}

double Distance(const Chroma& a, const Chroma& b) {
  const double dr = a.r - b.r, dg = a.g - b.g;
  // The third coordinate is 1 - r - g: its difference is -(dr + dg).
  return std::sqrt(dr * dr + dg * dg + (dr + dg) * (dr + dg));
}

}  // namespace

double ChromaticityDistance(const Rgb& a, const Rgb& b) {
  return Distance(ChromaOf(a.r, a.g, a.b), ChromaOf(b.r, b.g, b.b));
}

ColourAgreement MeasureColourAgreement(const TriangleMesh& mesh,
                                       const std::vector<Rgb>& vertex_colours,
                                       const Eigen::Isometry3d& camera_from_object,
                                       const CameraModel& camera, const DepthImage& depth,
                                       double depth_noise_at_1m, const ColourImage& colour,
                                       const ColourCheckOptions& options) {
  ColourAgreement out;
  if (vertex_colours.size() != mesh.vertices.size() || colour.width_px != depth.width_px ||
      colour.height_px != depth.height_px) {
    return out;
  }
  CameraModel pinhole = camera;
  pinhole.width_px = depth.width_px;
  pinhole.height_px = depth.height_px;
  pinhole.distortion.clear();
  RenderBuffers drawn;
  drawn.Reset(pinhole.width_px, pinhole.height_px);
  RasterizeMesh(mesh, camera_from_object, pinhole, 0, drawn);
  const Eigen::Isometry3d object_from_camera = camera_from_object.inverse();
  const int m = options.edge_margin_px;
  auto inside_model = [&](int x, int y) {
    for (const auto& [dx, dy] : {std::pair{-m, 0}, {m, 0}, {0, -m}, {0, m}}) {
      const int u = x + dx, v = y + dy;
      if (u < 0 || v < 0 || u >= drawn.width_px || v >= drawn.height_px) return false;
      if (drawn.face[drawn.Index(u, v)] < 0) return false;
    }
    return true;
  };
  for (int y = 0; y < drawn.height_px; ++y) {
    for (int x = 0; x < drawn.width_px; ++x) {
      const size_t p = drawn.Index(x, y);
      const int32_t face = drawn.face[p];
      if (face < 0) continue;
      const double model_z = drawn.depth_m[p];
      const double seen_z = depth.At(x, y);
      if (!std::isfinite(seen_z)) continue;
      const double gap =
          std::max(options.min_depth_gap_m, 3 * depth_noise_at_1m * model_z * model_z);
      if (std::abs(seen_z - model_z) > gap || !inside_model(x, y)) continue;
      const Eigen::Vector3d ray((x - pinhole.cx_px) / pinhole.fx_px,
                                (y - pinhole.cy_px) / pinhole.fy_px, 1);
      const Rgb model =
          Interpolated(mesh, vertex_colours, face, object_from_camera * (ray * model_z));
      const Chroma expected = ChromaOf(model.r, model.g, model.b);
      const Rgb& pixel = colour.At(x, y);
      const Chroma seen = ChromaOf(pixel.r, pixel.g, pixel.b);
      if (expected.brightness < options.min_brightness ||
          seen.brightness < options.min_brightness) {
        continue;
      }
      ++out.compared;
      if (Distance(expected, seen) <= options.max_chromaticity_distance) ++out.agreeing;
    }
  }
  return out;
}

}  // namespace afford
