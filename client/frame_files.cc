#include "client/frame_files.h"

#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "core/frames/depth_frame.h"
#include "core/frames/png.h"

namespace afford::client {
namespace {

namespace pb = ::affordance::v1;

std::string Extension(const std::string& path) {
  const size_t dot = path.rfind('.');
  std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

bool ReadBytes(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::stringstream s;
  s << in.rdbuf();
  *out = s.str();
  return true;
}

bool SetIntrinsics(const FrameFileOptions& o, pb::DepthFrame* frame, std::string* error) {
  if (!o.fx_px || !o.fy_px || !o.cx_px || !o.cy_px) {
    *error = "a depth image needs the camera intrinsics --fx --fy --cx --cy (pixels)";
    return false;
  }
  frame->mutable_intrinsics()->set_fx_px(*o.fx_px);
  frame->mutable_intrinsics()->set_fy_px(*o.fy_px);
  frame->mutable_intrinsics()->set_cx_px(*o.cx_px);
  frame->mutable_intrinsics()->set_cy_px(*o.cy_px);
  return true;
}

// u = fx x/z + cx and v = fy y/z + cy, least squares over the cloud's valid points.
bool FitIntrinsics(const pcl::PointCloud<pcl::PointXYZRGBA>& cloud, pb::CameraIntrinsics* out) {
  Eigen::Matrix2d au = Eigen::Matrix2d::Zero(), av = Eigen::Matrix2d::Zero();
  Eigen::Vector2d bu = Eigen::Vector2d::Zero(), bv = Eigen::Vector2d::Zero();
  int n = 0;
  for (uint32_t v = 0; v < cloud.height; ++v) {
    for (uint32_t u = 0; u < cloud.width; ++u) {
      const pcl::PointXYZRGBA& p = cloud.at(u, v);
      if (!std::isfinite(p.z) || p.z <= 0) continue;
      const Eigen::Vector2d ru(p.x / p.z, 1), rv(p.y / p.z, 1);
      au += ru * ru.transpose();
      bu += ru * u;
      av += rv * rv.transpose();
      bv += rv * v;
      ++n;
    }
  }
  if (n < 100) return false;
  const Eigen::Vector2d fu = au.ldlt().solve(bu), fv = av.ldlt().solve(bv);
  out->set_fx_px(fu[0]);
  out->set_cx_px(fu[1]);
  out->set_fy_px(fv[0]);
  out->set_cy_px(fv[1]);
  return std::isfinite(fu[0]) && std::isfinite(fv[0]) && fu[0] > 0 && fv[0] > 0;
}

// The cloud's colours as a PNG of its width x height, registered to its depth by construction
// (one colour per point); false when every point is black (a colour field left unfilled).
bool EncodePcdColours(const pcl::PointCloud<pcl::PointXYZRGBA>& cloud, std::string* png) {
  cv::Mat image(static_cast<int>(cloud.height), static_cast<int>(cloud.width), CV_8UC3);
  bool any = false;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const pcl::PointXYZRGBA& p = cloud[i];
    image.at<cv::Vec3b>(static_cast<int>(i / cloud.width), static_cast<int>(i % cloud.width)) =
        cv::Vec3b(p.b, p.g, p.r);
    any = any || p.r != 0 || p.g != 0 || p.b != 0;
  }
  std::vector<uchar> bytes;
  if (!any || !cv::imencode(".png", image, bytes)) return false;
  png->assign(bytes.begin(), bytes.end());
  return true;
}

bool LoadPcd(const std::string& path, const FrameFileOptions& options, pb::DepthFrame* frame,
             std::string* error) {
  pcl::PCLPointCloud2 fields;
  if (pcl::PCDReader().read(path, fields) < 0) {
    *error = "cannot read PCD file '" + path + "'";
    return false;
  }
  // A colour field (`rgb` or `rgba`, packed 8-bit channels), or none: then the colours read
  // are not the cloud's.
  const bool has_colour =
      std::any_of(fields.fields.begin(), fields.fields.end(),
                  [](const pcl::PCLPointField& f) { return f.name == "rgb" || f.name == "rgba"; });
  pcl::PointCloud<pcl::PointXYZRGBA> cloud;
  pcl::fromPCLPointCloud2(fields, cloud);
  if (cloud.height <= 1) {
    *error = "PCD file '" + path + "' is not an organised cloud (height 1); expected the " +
             "sensor's width x height points";
    return false;
  }
  frame->set_width_px(static_cast<int>(cloud.width));
  frame->set_height_px(static_cast<int>(cloud.height));
  frame->set_encoding(pb::DEPTH_32FC1);
  std::string data(cloud.size() * sizeof(float), '\0');
  for (size_t i = 0; i < cloud.size(); ++i) {
    const float z = std::isfinite(cloud[i].z) ? cloud[i].z : 0.0f;
    std::memcpy(&data[i * sizeof(float)], &z, sizeof(float));
  }
  frame->set_data(std::move(data));
  if (has_colour && options.pcd_colour && options.rgb_path.empty()) {
    std::string png;
    if (EncodePcdColours(cloud, &png)) frame->set_rgb_png(std::move(png));
  }
  if (options.fx_px) return SetIntrinsics(options, frame, error);
  if (!FitIntrinsics(cloud, frame->mutable_intrinsics())) {
    *error = "cannot fit intrinsics to PCD file '" + path + "'; give --fx --fy --cx --cy";
    return false;
  }
  return true;
}

}  // namespace

bool LoadDepthFrame(const std::string& path, const FrameFileOptions& options, pb::DepthFrame* frame,
                    std::string* error) {
  frame->Clear();
  frame->set_depth_units_per_m(options.depth_units_per_m);
  const std::string ext = Extension(path);
  bool loaded = false;
  try {
    if (ext == "pcd") {
      loaded = LoadPcd(path, options, frame, error);
    } else if (ext == "png" || ext == "tif" || ext == "tiff") {
      std::string bytes;
      if (!ReadBytes(path, &bytes)) {
        *error = "cannot read '" + path + "'";
        return false;
      }
      // A PNG's declared size before decoding it: a small file can claim a huge image.
      if (const auto size = afford::PngSize(bytes);
          size && (size->first > static_cast<uint32_t>(afford::kMaxFrameSidePx) ||
                   size->second > static_cast<uint32_t>(afford::kMaxFrameSidePx))) {
        *error = "'" + path + "' declares " + std::to_string(size->first) + "x" +
                 std::to_string(size->second) + " pixels; depth frames of at most " +
                 std::to_string(afford::kMaxFrameSidePx) + " pixels a side are read";
        return false;
      }
      const cv::Mat image =
          cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_UNCHANGED);
      if (image.empty()) {
        *error = "'" + path + "' is not a readable image";
        return false;
      }
      if (image.channels() != 1 || (image.depth() != CV_16U && image.depth() != CV_32F)) {
        *error = "'" + path + "' is not a depth image; expected one channel of 16-bit " +
                 "integers or 32-bit floats";
        return false;
      }
      frame->set_width_px(image.cols);
      frame->set_height_px(image.rows);
      if (ext == "png" && image.depth() == CV_16U) {
        frame->set_encoding(pb::DEPTH_PNG16);  // as it is: compressed on the wire
        frame->set_data(std::move(bytes));
      } else {
        frame->set_encoding(image.depth() == CV_16U ? pb::DEPTH_16UC1 : pb::DEPTH_32FC1);
        const cv::Mat packed = image.isContinuous() ? image : image.clone();
        frame->set_data(std::string(reinterpret_cast<const char*>(packed.data),
                                    packed.total() * packed.elemSize()));
      }
      loaded = SetIntrinsics(options, frame, error);
    } else {
      *error = "'" + path + "' has an unknown extension; expected .png (16-bit), .tif/.tiff " +
               "(16-bit or float) or .pcd (organised)";
      return false;
    }
  } catch (const std::exception& e) {
    *error = "cannot read '" + path + "': " + e.what();
    return false;
  }
  if (!loaded) return false;
  if (!options.rgb_path.empty()) {
    std::string rgb;
    if (!ReadBytes(options.rgb_path, &rgb)) {
      *error = "cannot read colour image '" + options.rgb_path + "'";
      return false;
    }
    frame->set_rgb_png(std::move(rgb));
  }
  return true;
}

}  // namespace afford::client
