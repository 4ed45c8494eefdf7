// How well the colour check (core/recognition/colour_check.h) tells an object from a look-alike
// of another colour, on synthetic table-top frames of the shared meshes, none of which has
// colours of its own: each mesh is painted here, two-toned about a height along its upright
// (as a can's label and lid, a mug's glaze and foot), in colours drawn per mesh. In each frame
// every object stands either in its own paint or in another mesh's paint (a look-alike: the
// same shape, another colour), and the check compares the mesh's own paint with the frame.
//
// What a real frame does to colours, drawn per frame: the camera's white balance (each channel
// times 0.85-1.15), exposure (0.6-1.2), pixel noise (sigma 4 of 255), colour registered to the
// depth only to 0-2 px in x and y; per object, a recognised pose off by 3 mm per axis and 2
// degrees; the frame's depth has a Kinect's noise. The check runs at that pose with its default
// options, so these figures are the check's, not recognition's (an answer it refuses must first
// have been named).
//
// Usage: colour_eval DATA [--frames N] [--seed S] [--png OUT.png]
//   prints, per source of the meshes and in all, how many objects in their own paint keep
//   agreement >= 0.5 (the default min_colour_agreement) and how many look-alikes fall below it
//   (and of those kept, how many were painted in the model's own chromaticities: no colour
//   check can tell those apart); --png draws the agreement's histograms of both.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "bench/shared_meshes.h"
#include "core/recognition/colour_check.h"
#include "sim/synthetic_scene.h"

namespace {

using afford::Rgb;

constexpr double kMaxTableTopM = 0.45;       // larger meshes are furniture
constexpr double kMinAgreement = 0.5;        // the service's default min_colour_agreement
constexpr double kKinectNoiseAt1m = 0.0028;  // what the frames' segmentation would measure

// Two colours and where along the upright (a share of the height) one gives way to the other.
struct Paint {
  Rgb lower, upper;
  double split = 0.5;
};

Rgb FromHsv(double h, double s, double v) {
  cv::Mat hsv(1, 1, CV_32FC3, cv::Scalar(h * 360, s, v)), rgb;
  cv::cvtColor(hsv, rgb, cv::COLOR_HSV2RGB);
  const cv::Vec3f c = rgb.at<cv::Vec3f>(0, 0);
  auto byte = [](float x) {
    return static_cast<uint8_t>(std::clamp(std::lround(x * 255), 0L, 255L));
  };
  return {byte(c[0]), byte(c[1]), byte(c[2])};
}

// A colour as objects have: any hue, mostly saturated, not dark; one in four white or grey.
Rgb ObjectColour(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  if (u(rng) < 0.25) return FromHsv(0, 0.05 * u(rng), 0.55 + 0.4 * u(rng));
  return FromHsv(u(rng), 0.3 + 0.7 * u(rng), 0.45 + 0.5 * u(rng));
}

Paint DrawPaint(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  return {ObjectColour(rng), ObjectColour(rng), 0.3 + 0.4 * u(rng)};
}

std::vector<Rgb> VertexPaint(const afford::bench::SharedMesh& m, const Paint& paint) {
  double lo = INFINITY, hi = -INFINITY;
  for (const Eigen::Vector3d& v : m.mesh.vertices) {
    lo = std::min(lo, v.dot(m.up_axis));
    hi = std::max(hi, v.dot(m.up_axis));
  }
  std::vector<Rgb> out;
  for (const Eigen::Vector3d& v : m.mesh.vertices)
    out.push_back((v.dot(m.up_axis) - lo) / (hi - lo) < paint.split ? paint.lower : paint.upper);
  return out;
}

std::vector<Rgb> FacePaint(const afford::TriangleMesh& mesh, const std::vector<Rgb>& vertices) {
  std::vector<Rgb> out;
  for (const Eigen::Vector3i& f : mesh.faces) {
    int sum[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      sum[0] += vertices[f[k]].r;
      sum[1] += vertices[f[k]].g;
      sum[2] += vertices[f[k]].b;
    }
    out.push_back({static_cast<uint8_t>(sum[0] / 3), static_cast<uint8_t>(sum[1] / 3),
                   static_cast<uint8_t>(sum[2] / 3)});
  }
  return out;
}

// The rendered colour image as a camera would give it (see the header).
afford::ColourImage AsACameraSeesIt(const afford::ColourImage& clean, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 4);
  const double exposure = 0.6 + 0.6 * u(rng);
  const double gain[3] = {exposure * (0.85 + 0.3 * u(rng)), exposure * (0.85 + 0.3 * u(rng)),
                          exposure * (0.85 + 0.3 * u(rng))};
  const int dx = static_cast<int>(u(rng) * 5) - 2, dy = static_cast<int>(u(rng) * 5) - 2;
  afford::ColourImage out = clean;
  for (int y = 0; y < clean.height_px; ++y) {
    for (int x = 0; x < clean.width_px; ++x) {
      const int sx = std::clamp(x + dx, 0, clean.width_px - 1);
      const int sy = std::clamp(y + dy, 0, clean.height_px - 1);
      const Rgb& c = clean.At(sx, sy);
      auto channel = [&](uint8_t v, int k) {
        return static_cast<uint8_t>(std::clamp(std::lround(v * gain[k] + noise(rng)), 0L, 255L));
      };
      out.pixels[static_cast<size_t>(y) * clean.width_px + x] = {channel(c.r, 0), channel(c.g, 1),
                                                                 channel(c.b, 2)};
    }
  }
  return out;
}

Eigen::Isometry3d Perturbed(const Eigen::Isometry3d& pose, std::mt19937_64& rng) {
  std::normal_distribution<double> mm(0, 0.003);
  std::normal_distribution<double> axis(0, 1);
  const Eigen::Vector3d turn_axis = Eigen::Vector3d(axis(rng), axis(rng), axis(rng)).normalized();
  Eigen::Isometry3d out = pose;
  out.linear() = Eigen::AngleAxisd(2 * M_PI / 180, turn_axis).toRotationMatrix() * pose.linear();
  out.translation() += Eigen::Vector3d(mm(rng), mm(rng), mm(rng));
  return out;
}

struct Tally {
  int own = 0, own_measured = 0, own_kept = 0;
  int alike = 0, alike_measured = 0, alike_refused = 0;
  int alike_kept_same_hue = 0;  // look-alikes kept whose paint has the model's chromaticities
};

// Both colours of one paint within the check's chromaticity tolerance of the other's.
bool SameChromaticities(const Paint& a, const Paint& b) {
  const double tolerance = afford::ColourCheckOptions{}.max_chromaticity_distance;
  return afford::ChromaticityDistance(a.lower, b.lower) <= tolerance &&
         afford::ChromaticityDistance(a.upper, b.upper) <= tolerance;
}

void Print(const std::string& what, const Tally& t) {
  auto share = [](int a, int b) { return b > 0 ? static_cast<double>(a) / b : 0.0; };
  std::printf("| %s | %d | %d | %d (%.3f) | %d | %d | %d (%.3f) | %d |\n", what.c_str(), t.own,
              t.own_measured, t.own_kept, share(t.own_kept, t.own_measured), t.alike,
              t.alike_measured, t.alike_refused, share(t.alike_refused, t.alike_measured),
              t.alike_kept_same_hue);
}

// Histograms of the agreement, own paint above (green) and look-alikes below (red).
void DrawHistograms(const std::vector<double>& own, const std::vector<double>& alike,
                    const std::string& path) {
  constexpr int kBins = 20, kW = 640, kH = 400, kMargin = 40, kBottom = 70;
  cv::Mat image(kH, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  auto bins = [&](const std::vector<double>& values) {
    std::vector<int> count(kBins, 0);
    for (const double v : values) ++count[std::min(kBins - 1, static_cast<int>(v * kBins))];
    return count;
  };
  const std::vector<int> a = bins(own), b = bins(alike);
  const int most =
      std::max(*std::max_element(a.begin(), a.end()), *std::max_element(b.begin(), b.end()));
  const int half = (kH - kMargin - kBottom) / 2, bin_w = (kW - 2 * kMargin) / kBins;
  const int axis_y = kMargin + half;
  for (int i = 0; i < kBins; ++i) {
    const int x = kMargin + i * bin_w;
    const int up = most > 0 ? a[i] * half / most : 0, down = most > 0 ? b[i] * half / most : 0;
    cv::rectangle(image, {x + 1, axis_y - up}, {x + bin_w - 1, axis_y}, cv::Scalar(80, 170, 60),
                  cv::FILLED);
    cv::rectangle(image, {x + 1, axis_y}, {x + bin_w - 1, axis_y + down}, cv::Scalar(60, 60, 210),
                  cv::FILLED);
  }
  const int cut = kMargin + static_cast<int>(kMinAgreement * kBins) * bin_w;
  cv::line(image, {cut, kMargin - 10}, {cut, kH - kBottom + 5}, cv::Scalar(0, 0, 0), 1);
  cv::line(image, {kMargin, axis_y}, {kW - kMargin, axis_y}, cv::Scalar(0, 0, 0), 1);
  auto text = [&](const std::string& s, cv::Point at) {
    cv::putText(image, s, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  };
  text("objects in their own colours (up)", {kMargin, kMargin - 15});
  text("look-alikes in another's colours (down)", {kMargin, kH - kBottom + 22});
  text("0", {kMargin - 4, kH - kBottom + 40});
  text("1", {kW - kMargin - 4, kH - kBottom + 40});
  text("0.5", {cut - 10, kH - kBottom + 40});
  text("agreement: share of the seen surface with the model's colour", {kMargin + 60, kH - 10});
  cv::imwrite(path, image);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: colour_eval DATA [--frames N] [--seed S] [--png OUT.png]\n");
    return 2;
  }
  int frames = 60;
  uint64_t seed = 1;
  std::string png;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--frames")
      frames = std::stoi(argv[i + 1]);
    else if (flag == "--seed")
      seed = std::stoull(argv[i + 1]);
    else if (flag == "--png")
      png = argv[i + 1];
  }
  std::vector<afford::bench::SharedMesh> meshes = afford::bench::LoadSharedMeshes(
      argv[1], {"ycb", "furniture"}, [](const std::string&, const afford::BoundingBox& box) {
        return (box.max - box.min).maxCoeff() <= kMaxTableTopM;
      });
  if (meshes.size() < 2) {
    std::fprintf(stderr, "colour_eval: fewer than two table-top meshes under %s\n", argv[1]);
    return 1;
  }
  std::mt19937_64 rng(seed);
  std::vector<Paint> paints;
  std::vector<std::vector<Rgb>> own_paint;
  for (const afford::bench::SharedMesh& m : meshes) {
    paints.push_back(DrawPaint(rng));
    own_paint.push_back(VertexPaint(m, paints.back()));
  }
  std::vector<afford::SceneModel> scene_models;
  for (const afford::bench::SharedMesh& m : meshes) scene_models.push_back({&m.mesh, &m.poses});

  std::map<std::string, Tally> by_source;
  std::vector<double> own_agreement, alike_agreement;
  std::uniform_real_distribution<double> u(0, 1);
  for (int f = 0; f < frames; ++f) {
    const int count = 3 + static_cast<int>(u(rng) * 3);
    const std::vector<afford::PlacedObject> placed =
        afford::RandomLayout(scene_models, count, 0.0, seed * 1000 + f);
    // Each object in its own paint or, half the time, in another mesh's.
    std::vector<bool> own(placed.size());
    std::vector<int> paint_of(placed.size());
    std::vector<std::vector<Rgb>> face_paint(placed.size());
    std::vector<afford::SceneModel> painted;
    std::vector<afford::PlacedObject> placed_painted = placed;
    for (size_t i = 0; i < placed.size(); ++i) {
      const int m = placed[i].model;
      own[i] = u(rng) < 0.5;
      int other = m;
      while (!own[i] && other == m)
        other = static_cast<int>(u(rng) * meshes.size()) % meshes.size();
      paint_of[i] = other;
      face_paint[i] =
          FacePaint(meshes[m].mesh, own[i] ? own_paint[m] : VertexPaint(meshes[m], paints[other]));
    }
    for (size_t i = 0; i < placed.size(); ++i) {
      painted.push_back(
          {&meshes[placed[i].model].mesh, &meshes[placed[i].model].poses, &face_paint[i]});
      placed_painted[i].model = static_cast<int>(i);
    }
    afford::SceneOptions options;
    options.seed = seed * 1000 + f;
    options.camera_distance_m = 0.7 + 0.6 * u(rng);
    options.camera_elevation_rad = (30 + 40 * u(rng)) * M_PI / 180;
    options.camera_azimuth_rad = u(rng) * 2 * M_PI;
    options.table_half_size_m = 1.0;
    auto scene = afford::RenderScene(painted, placed_painted, options);
    if (!scene.ok()) continue;
    const afford::ColourImage colour = AsACameraSeesIt(scene->colour, rng);
    for (size_t i = 0; i < placed.size(); ++i) {
      const int m = placed[i].model;
      const afford::ColourAgreement check = afford::MeasureColourAgreement(
          meshes[m].mesh, own_paint[m], Perturbed(scene->camera_from_object[i], rng),
          options.camera, scene->depth, kKinectNoiseAt1m, colour);
      const bool measured = check.measured(afford::ColourCheckOptions{});
      for (Tally* t : {&by_source[meshes[m].source], &by_source["all"]}) {
        if (own[i]) {
          ++t->own;
          t->own_measured += measured;
          t->own_kept += measured && check.share() >= kMinAgreement;
        } else {
          ++t->alike;
          t->alike_measured += measured;
          t->alike_refused += measured && check.share() < kMinAgreement;
          t->alike_kept_same_hue += measured && check.share() >= kMinAgreement &&
                                    SameChromaticities(paints[m], paints[paint_of[i]]);
        }
      }
      if (measured) (own[i] ? own_agreement : alike_agreement).push_back(check.share());
    }
    if ((f + 1) % 10 == 0) std::fprintf(stderr, "colour_eval: %d of %d frames\n", f + 1, frames);
  }
  std::printf(
      "| meshes | own paint | measured | kept (agreement >= 0.5) | look-alikes | measured | "
      "refused (< 0.5) | kept, of the model's chromaticities "
      "|\n|---|---|---|---|---|---|---|---|\n");
  for (const auto& [source, tally] : by_source)
    if (source != "all") Print(source, tally);
  Print("all", by_source["all"]);
  if (!png.empty()) DrawHistograms(own_agreement, alike_agreement, png);
  return 0;
}
