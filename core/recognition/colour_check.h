#pragma once
// Whether a model's colours agree with the frame's colour image where the model, at its
// recognised pose, is the surface the camera sees. Look-alikes in depth (a potted-meat can and a
// soup can of one size, a red bowl and a white one) differ in the colour of their surface.
//
// Colours are compared by chromaticity, (r, g, b) / (r + g + b): shading and the light's
// strength scale a surface's colour but keep its chromaticity, so a right model agrees in its
// lit and its shaded parts alike; a surface of another colour does not.

#include <Eigen/Geometry>
#include <vector>

#include "core/frames/colour_image.h"
#include "core/frames/depth_frame.h"
#include "core/geometry/camera.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"

namespace afford {

struct ColourCheckOptions {
  // A model pixel is the seen surface where the frame's depth is within this of the model's,
  // or within three times the depth noise at that distance where that is more.
  double min_depth_gap_m = 0.01;
  // Pixels darker than this ((r + g + b) / 765), in the frame or the model, say little of their
  // chromaticity and are not compared.
  double min_brightness = 0.08;
  // Chromaticities farther apart than this (Euclidean, in the r + g + b = 1 plane) disagree. A
  // camera's white balance off by a few hundred kelvin moves a white surface's by about 0.04.
  double max_chromaticity_distance = 0.08;
  // Model pixels this near the model's outline are skipped: the colour and depth images of a
  // sensor are registered to a pixel or two, and a pose is right to a few millimetres.
  int edge_margin_px = 2;
  // Fewer compared pixels than this measure nothing.
  int min_pixels = 50;
};

struct ColourAgreement {
  int compared = 0;  // model pixels seen, bright enough in both
  int agreeing = 0;  // of them, of the model's chromaticity
  bool measured(const ColourCheckOptions& options) const { return compared >= options.min_pixels; }
  double share() const { return compared > 0 ? static_cast<double>(agreeing) / compared : 0; }
};

// The Euclidean distance of two colours' chromaticities, (r, g, b) / (r + g + b); black is at
// the origin.
double ChromaticityDistance(const Rgb& a, const Rgb& b);

// `mesh` drawn at `camera_from_object` (`camera`: the depth's size, pinhole part), each pixel
// of the colour interpolated between its face's corners' `vertex_colours`, against `depth` (metres,
// NaN missing; `depth_noise_at_1m`: the frame's noise, growing with the square of the distance) and
// `colour` (the depth's size, registered to it).
ColourAgreement MeasureColourAgreement(const TriangleMesh& mesh,
                                       const std::vector<Rgb>& vertex_colours,
                                       const Eigen::Isometry3d& camera_from_object,
                                       const CameraModel& camera, const DepthImage& depth,
                                       double depth_noise_at_1m, const ColourImage& colour,
                                       const ColourCheckOptions& options = {});

}  // namespace afford
