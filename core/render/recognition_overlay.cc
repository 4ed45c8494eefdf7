#include "core/render/recognition_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/base/status_macros.h"
#include "core/frames/colour_image.h"
#include "core/frames/png.h"
#include "core/render/rasterizer.h"

namespace afford {
namespace {

// Depth as grey levels, near bright; no depth black.
cv::Mat ShadeDepth(const DepthImage& depth) {
  float lo = 1e9f, hi = 0;
  for (float z : depth.depth_m) {
    if (std::isfinite(z)) {
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  }
  cv::Mat image(depth.height_px, depth.width_px, CV_8UC3, cv::Scalar(0, 0, 0));
  const float span = std::max(hi - lo, 1e-3f);
  for (int y = 0; y < depth.height_px; ++y) {
    for (int x = 0; x < depth.width_px; ++x) {
      const float z = depth.At(x, y);
      if (!std::isfinite(z)) continue;
      const auto v = static_cast<uchar>(60 + 180 * (1 - (z - lo) / span));
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(v, v, v);
    }
  }
  return image;
}

const cv::Scalar kObjectColours[] = {{230, 160, 70}, {90, 90, 230},  {200, 90, 200},
                                     {70, 200, 230}, {230, 230, 90}, {150, 110, 60}};

}  // namespace

absl::StatusOr<std::string> RenderRecognitionOverlay(const DepthImage& depth,
                                                     const CameraModel& camera,
                                                     const std::string& rgb_png,
                                                     const std::vector<OverlayObject>& objects,
                                                     const std::vector<OverlayUnknown>& unknown) {
  try {
    cv::Mat image;
    if (!rgb_png.empty()) {
      ASSIGN_OR_RETURN(const ColourImage colour,
                       DecodeColourImage(rgb_png, depth.width_px, depth.height_px));
      image.create(colour.height_px, colour.width_px, CV_8UC3);
      for (int y = 0; y < colour.height_px; ++y) {
        for (int x = 0; x < colour.width_px; ++x) {
          const Rgb& c = colour.At(x, y);
          image.at<cv::Vec3b>(y, x) = cv::Vec3b(c.b, c.g, c.r);
        }
      }
    } else {
      image = ShadeDepth(depth);
    }
    CameraModel pinhole = camera;
    pinhole.width_px = depth.width_px;
    pinhole.height_px = depth.height_px;
    RenderBuffers buffers;
    buffers.Reset(pinhole.width_px, pinhole.height_px);
    for (size_t i = 0; i < objects.size(); ++i) {
      if (objects[i].mesh != nullptr) {
        RasterizeMesh(*objects[i].mesh, objects[i].camera_from_object, pinhole,
                      static_cast<int32_t>(i), buffers);
      }
    }
    // Models half transparent over the frame, shaded by their faces' slant to the camera.
    cv::Mat mask(image.rows, image.cols, CV_8U, cv::Scalar(0));
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        const size_t p = buffers.Index(x, y);
        const int32_t o = buffers.object[p];
        if (o < 0) continue;
        const TriangleMesh& mesh = *objects[o].mesh;
        const Eigen::Vector3d n =
            objects[o].camera_from_object.linear() * mesh.FaceNormal(buffers.face[p]);
        const double shade = 0.35 + 0.65 * std::abs(n.z());
        const cv::Scalar c = kObjectColours[o % 6];
        cv::Vec3b& pixel = image.at<cv::Vec3b>(y, x);
        for (int ch = 0; ch < 3; ++ch) {
          pixel[ch] = static_cast<uchar>(0.4 * pixel[ch] + 0.6 * c[ch] * shade);
        }
        mask.at<uchar>(y, x) = static_cast<uchar>(o + 1);
      }
    }
    for (size_t i = 0; i < objects.size(); ++i) {
      cv::Mat mine = mask == static_cast<uchar>(i + 1);
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(mine, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
      cv::drawContours(image, contours, -1, kObjectColours[i % 6], 2, cv::LINE_AA);
      // Text beside the object's projected origin, kept inside the picture.
      const Eigen::Vector3d origin = objects[i].camera_from_object.translation();
      if (origin.z() <= 0) continue;
      int x = static_cast<int>(camera.fx_px * origin.x() / origin.z() + camera.cx_px) + 12;
      int y = static_cast<int>(camera.fy_px * origin.y() / origin.z() + camera.cy_px) - 30;
      x = std::clamp(x, 2, std::max(2, image.cols - 200));
      y = std::clamp(y, 14, std::max(14, image.rows - 40));
      auto text = [&](const std::string& s, const cv::Scalar& colour, int line) {
        const cv::Point at(x, y + 15 * line);
        cv::putText(image, s, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3,
                    cv::LINE_AA);
        cv::putText(image, s, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
      };
      text(objects[i].title, cv::Scalar(255, 255, 255), 0);
      int line = 1;
      if (!objects[i].available.empty()) {
        text(absl::StrJoin(objects[i].available, " "), cv::Scalar(90, 230, 90), line++);
      }
      if (!objects[i].hidden.empty()) {
        text("hidden: " + absl::StrJoin(objects[i].hidden, " "), cv::Scalar(40, 160, 255), line);
      }
    }
    for (const OverlayUnknown& u : unknown) {
      cv::Mat mine(image.rows, image.cols, CV_8U, cv::Scalar(0));
      int x_min = image.cols, y_min = image.rows;
      for (const int pixel : u.pixels) {
        const int x = pixel % depth.width_px, y = pixel / depth.width_px;
        if (x >= image.cols || y >= image.rows) continue;
        cv::Vec3b& c = image.at<cv::Vec3b>(y, x);
        const uchar grey = static_cast<uchar>((c[0] + c[1] + c[2]) / 3);
        for (int ch = 0; ch < 3; ++ch) c[ch] = static_cast<uchar>(0.4 * grey + 0.6 * 170);
        mine.at<uchar>(y, x) = 255;
        x_min = std::min(x_min, x);
        y_min = std::min(y_min, y);
      }
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(mine, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
      cv::drawContours(image, contours, -1, cv::Scalar(200, 200, 200), 2, cv::LINE_AA);
      if (u.pixels.empty()) continue;
      const cv::Point at(std::clamp(x_min, 2, std::max(2, image.cols - 200)),
                         std::max(14, y_min - 6));
      cv::putText(image, u.title, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3,
                  cv::LINE_AA);
      cv::putText(image, u.title, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(220, 220, 220), 1,
                  cv::LINE_AA);
    }
    return EncodePng(image);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("overlay drawing failed: ", e.what()));
  }
}

}  // namespace afford
