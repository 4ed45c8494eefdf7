#include "core/frames/depth_frame.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "core/frames/png.h"

namespace afford {
namespace {

constexpr float kNoDepth = std::numeric_limits<float>::quiet_NaN();

const char* EncodingName(DepthEncoding e) {
  switch (e) {
    case DepthEncoding::k16UC1:
      return "16UC1";
    case DepthEncoding::k32FC1:
      return "32FC1";
    case DepthEncoding::kPng16:
      return "PNG16";
  }
  return "?";
}

absl::Status CheckCamera(const CameraModel& c) {
  if (c.width_px <= 0 || c.height_px <= 0 || c.width_px > kMaxFrameSidePx ||
      c.height_px > kMaxFrameSidePx) {
    return absl::InvalidArgumentError(absl::StrCat("depth frame size ", c.width_px, "x",
                                                   c.height_px,
                                                   " is not accepted; width and height "
                                                   "must be 1..",
                                                   kMaxFrameSidePx, " pixels"));
  }
  for (const auto& [name, v] : {std::pair<const char*, double>{"fx", c.fx_px}, {"fy", c.fy_px}}) {
    if (!(std::isfinite(v) && v > 0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "intrinsic ", name, " is ", v, "; focal lengths must be positive finite pixels"));
    }
  }
  for (const auto& [name, v] : {std::pair<const char*, double>{"cx", c.cx_px}, {"cy", c.cy_px}}) {
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "intrinsic ", name, " is not finite; expected the principal point in pixels"));
    }
  }
  // The principal point lies in the image; outside it the intrinsics are another camera's or
  // another resolution's.
  if (c.cx_px < 0 || c.cx_px > c.width_px || c.cy_px < 0 || c.cy_px > c.height_px) {
    return absl::InvalidArgumentError(
        absl::StrCat("the principal point (cx ", c.cx_px, ", cy ", c.cy_px, ") lies outside the ",
                     c.width_px, " x ", c.height_px, " image: intrinsics for another resolution?"));
  }
  const size_t n = c.distortion.size();
  if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
    return absl::InvalidArgumentError(absl::StrCat(
        "distortion has ", n, " coefficients; OpenCV takes 4, 5, 8, 12 or 14 (k1 k2 p1 p2 ...)"));
  }
  for (double d : c.distortion) {
    if (!std::isfinite(d))
      return absl::InvalidArgumentError("distortion coefficient is not finite");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<DepthImage> DecodeDepthFrame(const EncodedDepthFrame& frame) {
  const CameraModel& c = frame.camera;
  if (absl::Status s = CheckCamera(c); !s.ok()) return s;
  const size_t pixels = static_cast<size_t>(c.width_px) * c.height_px;
  const bool sixteen = frame.encoding != DepthEncoding::k32FC1;
  if (sixteen && !(std::isfinite(frame.depth_units_per_m) && frame.depth_units_per_m > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "depth_units_per_m is ", frame.depth_units_per_m,
        "; expected a positive scale (1000 for millimetres, 5000 TUM, 10000 YCB-Video)"));
  }
  DepthImage out;
  out.width_px = c.width_px;
  out.height_px = c.height_px;
  // Allocated only once the data is known to hold the frame: a request of a few bytes claiming
  // 8192 x 8192 pixels must not cost 256 MB before it is refused.
  auto allocate = [&] { out.depth_m.assign(pixels, kNoDepth); };
  auto store16 = [&](const uint16_t* values) {
    allocate();
    const float scale = static_cast<float>(1.0 / frame.depth_units_per_m);
    for (size_t i = 0; i < pixels; ++i) {
      if (values[i] == 0) continue;
      out.depth_m[i] = values[i] * scale;
      ++out.valid_pixels;
    }
  };
  switch (frame.encoding) {
    case DepthEncoding::k16UC1:
    case DepthEncoding::k32FC1: {
      const size_t expected = pixels * (sixteen ? 2 : 4);
      if (frame.data.size() != expected) {
        return absl::InvalidArgumentError(absl::StrCat(
            "depth frame is ", c.width_px, "x", c.height_px, " ", EncodingName(frame.encoding),
            " but carries ", frame.data.size(), " bytes; expected ", expected));
      }
      if (sixteen) {
        std::vector<uint16_t> values(pixels);
        std::memcpy(values.data(), frame.data.data(), expected);  // little-endian hosts only
        store16(values.data());
      } else {
        std::vector<float> values(pixels);
        std::memcpy(values.data(), frame.data.data(), expected);
        allocate();
        for (size_t i = 0; i < pixels; ++i) {
          if (!(std::isfinite(values[i]) && values[i] > 0)) continue;
          out.depth_m[i] = values[i];
          ++out.valid_pixels;
        }
      }
      break;
    }
    case DepthEncoding::kPng16: {
      // The usual kind read fast; any other left to OpenCV, which reads (and names) them all.
      absl::StatusOr<std::optional<Gray16Image>> fast =
          DecodeGray16Png(frame.data, kMaxFrameSidePx);
      if (!fast.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("depth frame of ", frame.data.size(), " bytes is not a PNG image (",
                         fast.status().message(), "); expected a 16-bit single-channel PNG"));
      }
      if (fast->has_value()) {
        const Gray16Image& image = **fast;
        if (image.width_px != c.width_px || image.height_px != c.height_px) {
          return absl::InvalidArgumentError(absl::StrCat("depth PNG is ", image.width_px, "x",
                                                         image.height_px, "; the request says ",
                                                         c.width_px, "x", c.height_px));
        }
        store16(image.pixels.data());
        break;
      }
      cv::Mat png;
      try {
        png = cv::imdecode(cv::Mat(1, static_cast<int>(frame.data.size()), CV_8U,
                                   const_cast<char*>(frame.data.data())),
                           cv::IMREAD_UNCHANGED);
      } catch (const cv::Exception&) {
        png = cv::Mat();
      }
      if (png.empty()) {
        return absl::InvalidArgumentError(
            absl::StrCat("depth frame of ", frame.data.size(),
                         " bytes is not a PNG image; expected a 16-bit "
                         "single-channel PNG"));
      }
      if (png.type() != CV_16UC1) {
        return absl::InvalidArgumentError(absl::StrCat("depth PNG has ", png.channels(),
                                                       " channel(s) of ", png.elemSize1() * 8,
                                                       " bits; expected one 16-bit channel"));
      }
      if (png.cols != c.width_px || png.rows != c.height_px) {
        return absl::InvalidArgumentError(absl::StrCat("depth PNG is ", png.cols, "x", png.rows,
                                                       "; the request says ", c.width_px, "x",
                                                       c.height_px));
      }
      if (!png.isContinuous()) png = png.clone();
      store16(png.ptr<uint16_t>(0));
      break;
    }
    default:
      return absl::InvalidArgumentError("unknown depth encoding; expected 16UC1, 32FC1 or PNG16");
  }
  if (out.valid_pixels == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("depth frame ", c.width_px, "x", c.height_px,
                     " has no valid depth pixel (all zero, NaN or negative)"));
  }
  return out;
}

OrganizedCloud BackProject(const DepthImage& depth, const CameraModel& camera) {
  OrganizedCloud cloud;
  cloud.width_px = depth.width_px;
  cloud.height_px = depth.height_px;
  cloud.camera = camera;
  const size_t pixels = static_cast<size_t>(depth.width_px) * depth.height_px;
  cloud.points.assign(pixels, Eigen::Vector3f::Constant(kNoDepth));
  // Normalised image coordinates per pixel: (u - cx) / fx, or undistorted ones.
  std::vector<float> nx(pixels), ny(pixels);
  if (camera.distortion.empty()) {
    for (int y = 0; y < depth.height_px; ++y) {
      for (int x = 0; x < depth.width_px; ++x) {
        nx[static_cast<size_t>(y) * depth.width_px + x] =
            static_cast<float>((x - camera.cx_px) / camera.fx_px);
        ny[static_cast<size_t>(y) * depth.width_px + x] =
            static_cast<float>((y - camera.cy_px) / camera.fy_px);
      }
    }
  } else {
    std::vector<cv::Point2f> distorted(pixels), undistorted;
    for (int y = 0; y < depth.height_px; ++y) {
      for (int x = 0; x < depth.width_px; ++x) {
        distorted[static_cast<size_t>(y) * depth.width_px + x] = cv::Point2f(x, y);
      }
    }
    const cv::Matx33d k(camera.fx_px, 0, camera.cx_px, 0, camera.fy_px, camera.cy_px, 0, 0, 1);
    cv::undistortPoints(distorted, undistorted, k, camera.distortion);
    for (size_t i = 0; i < pixels; ++i) {
      nx[i] = undistorted[i].x;
      ny[i] = undistorted[i].y;
    }
  }
  for (size_t i = 0; i < pixels; ++i) {
    const float z = depth.depth_m[i];
    if (std::isnan(z)) continue;
    cloud.points[i] = Eigen::Vector3f(nx[i] * z, ny[i] * z, z);
  }
  return cloud;
}

}  // namespace afford
