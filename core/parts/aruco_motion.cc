#include "core/parts/aruco_motion.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace afford {
namespace {

const std::vector<std::pair<std::string, int>>& Dictionaries() {
  static const std::vector<std::pair<std::string, int>> kDictionaries = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
      {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
      {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5},
      {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9},
      {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10},
      {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11},
  };
  return kDictionaries;
}

cv::Mat CameraMatrix(const CameraModel& c) {
  return (cv::Mat_<double>(3, 3) << c.fx_px, 0, c.cx_px, 0, c.fy_px, c.cy_px, 0, 0, 1);
}

cv::Mat Distortion(const CameraModel& c) {
  cv::Mat d(1, static_cast<int>(c.distortion.size()), CV_64F);
  for (size_t i = 0; i < c.distortion.size(); ++i)
    d.at<double>(0, static_cast<int>(i)) = c.distortion[i];
  return d;
}

Eigen::Isometry3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rotation;
  cv::cv2eigen(r, rotation);
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = rotation;
  out.translation() = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return out;
}

void ToRvecTvec(const Eigen::Isometry3d& t, cv::Mat& rvec, cv::Mat& tvec) {
  cv::Mat r;
  const Eigen::Matrix3d rotation = t.linear();
  cv::eigen2cv(rotation, r);
  cv::Rodrigues(r, rvec);
  tvec = (cv::Mat_<double>(3, 1) << t.translation().x(), t.translation().y(), t.translation().z());
}

// The marker's corners in its own frame, in ArUco's order (x right, y up, z out of the table).
std::vector<Eigen::Vector3d> MarkerCorners(double length_m) {
  const double h = length_m / 2;
  return {{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

Eigen::Matrix3d ChordalMean(const std::vector<Eigen::Matrix3d>& rotations) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& r : rotations) sum += r;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// The paper's: roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) averaged one by one.
Eigen::Isometry3d EulerAverage(const std::vector<Eigen::Isometry3d>& estimates) {
  double roll = 0, pitch = 0, yaw = 0;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (const Eigen::Isometry3d& e : estimates) {
    const Eigen::Matrix3d& r = e.linear();
    roll += std::atan2(r(2, 1), r(2, 2));
    pitch += std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
    yaw += std::atan2(r(1, 0), r(0, 0));
    t += e.translation();
  }
  const double n = static_cast<double>(estimates.size());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = (Eigen::AngleAxisd(yaw / n, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(pitch / n, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(roll / n, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
  out.translation() = t / n;
  return out;
}

}  // namespace

const std::vector<std::string>& MarkerDictionaryNames() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> names;
    for (const auto& [name, id] : Dictionaries()) names.push_back(name);
    return names;
  }();
  return kNames;
}

absl::StatusOr<int> MarkerDictionaryId(const std::string& name) {
  for (const auto& [known, id] : Dictionaries()) {
    if (known == name) return id;
  }
  return absl::InvalidArgumentError(absl::StrCat("unknown marker dictionary '", name, "'; known: ",
                                                 absl::StrJoin(MarkerDictionaryNames(), ", ")));
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / M_PI;
}

absl::StatusOr<std::vector<MarkerPose>> DetectMarkers(std::string_view image_bytes,
                                                      const CameraModel& camera,
                                                      const MarkerOptions& options) {
  const absl::StatusOr<int> dictionary_id = MarkerDictionaryId(options.dictionary);
  if (!dictionary_id.ok()) return dictionary_id.status();
  if (!(options.marker_length_m > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("marker length must be positive; got ", options.marker_length_m, " m"));
  }
  if (!(camera.fx_px > 0) || !(camera.fy_px > 0)) {
    return absl::InvalidArgumentError("marker detection needs intrinsics with fx_px, fy_px > 0");
  }
  std::vector<MarkerPose> markers;
  try {
    const std::vector<uchar> buffer(image_bytes.begin(), image_bytes.end());
    const cv::Mat image = cv::imdecode(buffer, cv::IMREAD_GRAYSCALE);
    if (image.empty()) {
      return absl::InvalidArgumentError("the colour image is no PNG or JPEG that OpenCV reads");
    }
    if (image.cols != camera.width_px || image.rows != camera.height_px) {
      return absl::InvalidArgumentError(absl::StrCat("the colour image is ", image.cols, "x",
                                                     image.rows, "; the camera is ",
                                                     camera.width_px, "x", camera.height_px));
    }
    const cv::Ptr<cv::aruco::Dictionary> dictionary =
        cv::aruco::getPredefinedDictionary(*dictionary_id);
    cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
    params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(image, dictionary, corners, ids, params);
    const cv::Mat k = CameraMatrix(camera), dist = Distortion(camera);
    std::vector<cv::Point3f> object;
    for (const Eigen::Vector3d& c : MarkerCorners(options.marker_length_m)) {
      object.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()), 0.f);
    }
    for (size_t i = 0; i < ids.size(); ++i) {
      cv::Mat rvec, tvec;
      if (!cv::solvePnP(object, corners[i], k, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE_SQUARE)) {
        continue;
      }
      MarkerPose pose;
      pose.id = ids[i];
      pose.camera_from_marker = FromRvecTvec(rvec, tvec);
      for (const cv::Point2f& p : corners[i]) pose.corners_px.emplace_back(p.x, p.y);
      markers.push_back(std::move(pose));
    }
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("marker detection failed: ", e.what()));
  }
  // A marker id seen twice is ambiguous (a reflection, or a second print): drop both.
  std::map<int, int> seen;
  for (const MarkerPose& m : markers) ++seen[m.id];
  markers.erase(std::remove_if(markers.begin(), markers.end(),
                               [&](const MarkerPose& m) { return seen[m.id] > 1; }),
                markers.end());
  std::sort(markers.begin(), markers.end(),
            [](const MarkerPose& a, const MarkerPose& b) { return a.id < b.id; });
  return markers;
}

int RefineMarkersWithDepth(const DepthImage& depth, const CameraModel& camera,
                           double marker_length_m, std::vector<MarkerPose>& markers) {
  if (depth.width_px != camera.width_px || depth.height_px != camera.height_px) return 0;
  const OrganizedCloud cloud = BackProject(depth, camera);
  const cv::Mat k = CameraMatrix(camera), dist = Distortion(camera);
  const std::vector<Eigen::Vector3d> model = MarkerCorners(marker_length_m);
  int refined = 0;
  for (MarkerPose& marker : markers) {
    std::vector<cv::Point2f> quad;
    for (const Eigen::Vector2d& c : marker.corners_px) {
      quad.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
    }
    const cv::Rect box = cv::boundingRect(quad) & cv::Rect(0, 0, camera.width_px, camera.height_px);
    std::vector<Eigen::Vector3d> points;
    for (int y = box.y; y < box.y + box.height; ++y) {
      for (int x = box.x; x < box.x + box.width; ++x) {
        // Inside the quad, one pixel in from its edge (depth edges blur into the print).
        if (cv::pointPolygonTest(quad, cv::Point2f(x + 0.f, y + 0.f), true) < 1.0) continue;
        const Eigen::Vector3f& p = cloud.At(x, y);
        if (std::isfinite(p.z())) points.push_back(p.cast<double>());
      }
    }
    if (points.size() < 30) continue;
    // Plane by PCA, refitted once without the points beyond 3 sigma (or 5 mm).
    Eigen::Vector3d centre, normal;
    for (int pass = 0; pass < 2; ++pass) {
      centre = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& p : points) centre += p;
      centre /= static_cast<double>(points.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const Eigen::Vector3d& p : points) cov += (p - centre) * (p - centre).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      normal = eig.eigenvectors().col(0);
      if (pass == 1) break;
      const double sigma = std::sqrt(eig.eigenvalues()(0) / static_cast<double>(points.size()));
      const double limit = std::max(3 * sigma, 0.005);
      std::vector<Eigen::Vector3d> kept;
      for (const Eigen::Vector3d& p : points) {
        if (std::abs((p - centre).dot(normal)) <= limit) kept.push_back(p);
      }
      if (kept.size() < 30) break;
      points = std::move(kept);
    }
    // The corners' rays (undistorted) meet the plane.
    std::vector<cv::Point2f> undistorted;
    try {
      cv::undistortPoints(quad, undistorted, k, dist);
    } catch (const cv::Exception&) {
      continue;
    }
    std::vector<Eigen::Vector3d> corners;
    for (const cv::Point2f& u : undistorted) {
      const Eigen::Vector3d ray(u.x, u.y, 1.0);
      const double along = ray.dot(normal);
      if (std::abs(along) < 1e-6) break;
      corners.push_back(ray * (centre.dot(normal) / along));
    }
    if (corners.size() != 4) continue;
    // Rigid fit of the printed square to the four corners (Kabsch).
    Eigen::Vector3d mean_model = Eigen::Vector3d::Zero(), mean_seen = Eigen::Vector3d::Zero();
    for (int c = 0; c < 4; ++c) {
      mean_model += model[c] / 4;
      mean_seen += corners[c] / 4;
    }
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (int c = 0; c < 4; ++c) h += (model[c] - mean_model) * (corners[c] - mean_seen).transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
    marker.camera_from_marker.linear() = svd.matrixV() * d * svd.matrixU().transpose();
    marker.camera_from_marker.translation() =
        mean_seen - marker.camera_from_marker.linear() * mean_model;
    ++refined;
  }
  return refined;
}

absl::StatusOr<CameraMotion> EstimateCameraMotion(const std::vector<MarkerPose>& first,
                                                  const std::vector<MarkerPose>& current,
                                                  const CameraModel& camera, double marker_length_m,
                                                  MotionAverage average) {
  std::map<int, const MarkerPose*> in_first;
  for (const MarkerPose& m : first) in_first[m.id] = &m;
  std::vector<int> ids;
  std::vector<Eigen::Isometry3d> estimates;
  std::vector<const MarkerPose*> first_of, current_of;
  for (const MarkerPose& m : current) {
    auto it = in_first.find(m.id);
    if (it == in_first.end()) continue;
    ids.push_back(m.id);
    estimates.push_back(it->second->camera_from_marker * m.camera_from_marker.inverse());
    first_of.push_back(it->second);
    current_of.push_back(&m);
  }
  if (ids.empty()) {
    auto list = [](const std::vector<MarkerPose>& markers) {
      std::vector<int> v;
      for (const MarkerPose& m : markers) v.push_back(m.id);
      return v.empty() ? std::string("none") : absl::StrJoin(v, ",");
    };
    return absl::FailedPreconditionError(
        absl::StrCat("no marker of the first frame is visible (first frame: ", list(first),
                     "; this frame: ", list(current), ")"));
  }

  CameraMotion motion;
  std::vector<bool> inlier(ids.size(), true);
  if (average == MotionAverage::kPaperEuler) {
    motion.first_from_current = EulerAverage(estimates);
  } else {
    // Rotation mean over the inliers, then reject markers far from it, once.
    auto fit = [&]() {
      std::vector<Eigen::Matrix3d> rotations;
      Eigen::Vector3d t = Eigen::Vector3d::Zero();
      int n = 0;
      for (size_t i = 0; i < ids.size(); ++i) {
        if (!inlier[i]) continue;
        rotations.push_back(estimates[i].linear());
        t += estimates[i].translation();
        ++n;
      }
      Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
      out.linear() = ChordalMean(rotations);
      out.translation() = t / n;
      return out;
    };
    motion.first_from_current = fit();
    if (ids.size() >= 3) {
      std::vector<double> angles, offsets;
      for (const Eigen::Isometry3d& e : estimates) {
        angles.push_back(RotationAngleDeg(e.linear(), motion.first_from_current.linear()));
        offsets.push_back((e.translation() - motion.first_from_current.translation()).norm());
      }
      const double angle_limit = std::max(3 * Median(angles), 0.5);
      const double offset_limit = std::max(3 * Median(offsets), 0.005);
      for (size_t i = 0; i < ids.size(); ++i) {
        inlier[i] = angles[i] <= angle_limit && offsets[i] <= offset_limit;
      }
      if (std::count(inlier.begin(), inlier.end(), true) == 0) inlier.assign(ids.size(), true);
      motion.first_from_current = fit();
    }
    if (average == MotionAverage::kJointPnp) {
      // Corners of the inlier markers, in the first camera's frame, against where they are
      // seen now: one camera pose for all of them.
      std::vector<cv::Point3f> object;
      std::vector<cv::Point2f> image;
      const std::vector<Eigen::Vector3d> corners = MarkerCorners(marker_length_m);
      for (size_t i = 0; i < ids.size(); ++i) {
        if (!inlier[i]) continue;
        for (int c = 0; c < 4; ++c) {
          const Eigen::Vector3d p = first_of[i]->camera_from_marker * corners[c];
          object.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                              static_cast<float>(p.z()));
          image.emplace_back(static_cast<float>(current_of[i]->corners_px[c].x()),
                             static_cast<float>(current_of[i]->corners_px[c].y()));
        }
      }
      try {
        cv::Mat rvec, tvec;
        ToRvecTvec(motion.first_from_current.inverse(), rvec, tvec);
        if (cv::solvePnP(object, image, CameraMatrix(camera), Distortion(camera), rvec, tvec,
                         /*useExtrinsicGuess=*/true, cv::SOLVEPNP_ITERATIVE)) {
          motion.first_from_current = FromRvecTvec(rvec, tvec).inverse();
        }
      } catch (const cv::Exception&) {
        // Keep the rotation mean: a failed refinement is no reason to lose the frame.
      }
    }
  }
  std::vector<double> spread;
  for (size_t i = 0; i < ids.size(); ++i) {
    (inlier[i] ? motion.markers_used : motion.markers_rejected).push_back(ids[i]);
    if (inlier[i]) {
      spread.push_back(RotationAngleDeg(estimates[i].linear(), motion.first_from_current.linear()));
    }
  }
  motion.spread_deg = Median(spread);
  return motion;
}

}  // namespace afford
