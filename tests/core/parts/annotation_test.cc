// Semi-automatic annotation (paper 001 §4) on synthetic sequences with exact ground truth:
// camera motion from ArUco markers, label images from the first frame's poses, ICP pose
// refinement, and the errors bad input gets.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "core/geometry/primitives.h"
#include "core/parts/aruco_motion.h"
#include "core/parts/pose_refinement.h"
#include "core/render/label_render.h"
#include "sim/demo_models.h"
#include "sim/synthetic_sequence.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/suite_set_up.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;

// The labelled demo models on a table ringed by 12 markers, and a camera orbiting it.
class AnnotationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_set_up_.Run([] {
      demos_ = new std::vector<DemoModel>(MakeDemoModels());
      const SequenceSetup setup = DemoToolTable(*demos_);
      ASSERT_EQ(setup.objects.size(), 6u);
      absl::StatusOr<SyntheticSequence> sequence = SyntheticSequence::Make(setup);
      ASSERT_THAT(sequence.status(), IsOk());
      sequence_ = new SyntheticSequence(*std::move(sequence));
      cameras_ = new std::vector<Eigen::Isometry3d>(
          OrbitCameras(12, 0.75, 50 * M_PI / 180, 65 * M_PI / 180, -M_PI / 2, M_PI));
      frames_ = new std::vector<SequenceFrame>();
      for (size_t i = 0; i < cameras_->size(); ++i) {
        absl::StatusOr<SequenceFrame> frame = sequence_->Render((*cameras_)[i], 100 + i);
        ASSERT_THAT(frame.status(), IsOk());
        frames_->push_back(*std::move(frame));
      }
    });
  }
  void SetUp() override { ASSERT_TRUE(suite_set_up_.ok()) << suite_set_up_.failures(); }
  inline static afford::testing::SuiteSetUp suite_set_up_;
  static void TearDownTestSuite() {
    delete frames_;
    delete cameras_;
    delete sequence_;
    delete demos_;
  }

  static const CameraModel& Camera() { return sequence_->setup().camera; }

  static DepthImage Depth(int frame) {
    DepthImage depth;
    depth.width_px = Camera().width_px;
    depth.height_px = Camera().height_px;
    for (uint16_t mm : (*frames_)[frame].depth_mm) depth.depth_m.push_back(mm ? mm / 1000.0f : NAN);
    return depth;
  }

  // Markers of a frame, their poses refined by its depth unless `image_only`.
  static std::vector<MarkerPose> Markers(int frame, bool image_only = false) {
    absl::StatusOr<std::vector<MarkerPose>> markers =
        DetectMarkers((*frames_)[frame].rgb_png, Camera(), sequence_->setup().markers);
    EXPECT_THAT(markers.status(), IsOk());
    if (!markers.ok()) return {};
    if (!image_only) {
      RefineMarkersWithDepth(Depth(frame), Camera(), sequence_->setup().markers.marker_length_m,
                             *markers);
    }
    return *markers;
  }

  static Eigen::Isometry3d TrueFirstFromCurrent(int frame) {
    return (*cameras_)[0] * (*cameras_)[frame].inverse();
  }

  // Label image of every object seen from frame i, given the first camera's object poses and
  // the first camera from camera i.
  static LabelImage Labels(const Eigen::Isometry3d& first_from_current) {
    std::vector<LabelledModel> models;
    for (const SequenceObject& o : sequence_->setup().objects) {
      models.push_back(
          {o.mesh, o.labels, first_from_current.inverse() * (*cameras_)[0] * o.world_from_object});
    }
    return RenderLabelImage(models, Camera(), LabelRenderMode::kRasterize);
  }

  static std::vector<DemoModel>* demos_;
  static SyntheticSequence* sequence_;
  static std::vector<Eigen::Isometry3d>* cameras_;
  static std::vector<SequenceFrame>* frames_;
};

std::vector<DemoModel>* AnnotationTest::demos_ = nullptr;
SyntheticSequence* AnnotationTest::sequence_ = nullptr;
std::vector<Eigen::Isometry3d>* AnnotationTest::cameras_ = nullptr;
std::vector<SequenceFrame>* AnnotationTest::frames_ = nullptr;

TEST_F(AnnotationTest, EveryMarkerIsFoundWhereItWasPrinted) {
  const std::vector<MarkerPose> markers = Markers(0);
  ASSERT_GE(markers.size(), 9u);
  for (const MarkerPose& m : markers) {
    const Eigen::Vector2d centre = sequence_->setup().marker_centres[m.id].second;
    const Eigen::Vector3d truth = (*cameras_)[0] * Eigen::Vector3d(centre.x(), centre.y(), 0);
    EXPECT_LT((m.camera_from_marker.translation() - truth).norm(), 0.01) << "marker " << m.id;
  }
}

TEST_F(AnnotationTest, CameraMotionFromMarkersMatchesTheTruth) {
  const std::vector<MarkerPose> first = Markers(0);
  struct Error {
    double max_deg = 0, max_mm = 0, sum_deg = 0, sum_mm = 0;
  };
  std::map<MotionAverage, Error> errors;
  for (int i = 1; i < static_cast<int>(frames_->size()); ++i) {
    const std::vector<MarkerPose> current = Markers(i);
    const Eigen::Isometry3d truth = TrueFirstFromCurrent(i);
    for (MotionAverage method :
         {MotionAverage::kPaperEuler, MotionAverage::kRotationMean, MotionAverage::kJointPnp}) {
      absl::StatusOr<CameraMotion> motion = EstimateCameraMotion(
          first, current, Camera(), sequence_->setup().markers.marker_length_m, method);
      ASSERT_THAT(motion.status(), IsOk());
      const double deg = RotationAngleDeg(motion->first_from_current.linear(), truth.linear());
      const double mm =
          1000 * (motion->first_from_current.translation() - truth.translation()).norm();
      Error& e = errors[method];
      e.max_deg = std::max(e.max_deg, deg);
      e.max_mm = std::max(e.max_mm, mm);
      e.sum_deg += deg;
      e.sum_mm += mm;
    }
  }
  const double n = frames_->size() - 1.0;
  for (const auto& [method, e] : errors) {
    std::printf("method %d: rotation mean %.3f max %.3f deg, translation mean %.2f max %.2f mm\n",
                static_cast<int>(method), e.sum_deg / n, e.max_deg, e.sum_mm / n, e.max_mm);
  }
  // The joint fit (depth-refined corners of the first frame against this frame's corners) is
  // the one annotation uses: within 0.3 degrees and 3 mm on every frame.
  EXPECT_LT(errors[MotionAverage::kJointPnp].max_deg, 0.3);
  EXPECT_LT(errors[MotionAverage::kJointPnp].max_mm, 3.0);
  // The rotation mean with outliers rejected beats the paper's per-component average.
  EXPECT_LT(errors[MotionAverage::kRotationMean].max_deg,
            errors[MotionAverage::kPaperEuler].max_deg);
}

// Label images made from the first frame's poses and the estimated camera motion against
// those from the true motion: mean IoU over the sequence (pixels of every frame pooled, as
// the paper's Table 3 and `affordctl eval segmentation` count), aim 0.95.
TEST_F(AnnotationTest, LabelImagesFromEstimatedMotionMatchThoseFromTheTruth) {
  const std::vector<MarkerPose> first = Markers(0);
  LabelIou pooled;
  double worst_frame = 1;
  for (int i = 1; i < static_cast<int>(frames_->size()); ++i) {
    absl::StatusOr<CameraMotion> motion =
        EstimateCameraMotion(first, Markers(i), Camera(),
                             sequence_->setup().markers.marker_length_m, MotionAverage::kJointPnp);
    ASSERT_THAT(motion.status(), IsOk());
    const LabelImage estimated = Labels(motion->first_from_current);
    const LabelImage truth = Labels(TrueFirstFromCurrent(i));
    LabelIou frame;
    frame.Add(estimated, truth);
    worst_frame = std::min(worst_frame, frame.Mean());
    pooled.Add(estimated, truth);
  }
  std::printf("mean IoU over the sequence %.4f, worst frame %.4f\n", pooled.Mean(), worst_frame);
  EXPECT_GE(pooled.Mean(), 0.95);
}

// Average distance between the model's vertices in two poses (ADD), millimetres.
double AverageDistanceMm(const TriangleMesh& mesh, const Eigen::Isometry3d& a,
                         const Eigen::Isometry3d& b) {
  double sum = 0;
  for (const Eigen::Vector3d& v : mesh.vertices) sum += (a * v - b * v).norm();
  return 1000 * sum / mesh.vertices.size();
}

// Every object from 1.5 cm and 6 degrees off (ADD 19-28 mm): ICP brings it back to within
// 3 mm ADD, a tenth of where it started, under the Kinect noise model. The bowl turns about
// its axis freely: its centre within 3 mm and its axis within 2 degrees instead.
TEST_F(AnnotationTest, IcpBringsAPerturbedPoseBack) {
  const DepthImage depth = Depth(0);
  for (int object = 0; object < static_cast<int>(sequence_->setup().objects.size()); ++object) {
    const SequenceObject& o = sequence_->setup().objects[object];
    const bool symmetric = object == 5;  // the bowl
    const Eigen::Isometry3d truth = (*cameras_)[0] * o.world_from_object;
    Eigen::Isometry3d start = truth;
    start.pretranslate(Eigen::Vector3d(0.012, -0.008, 0.006));
    start.rotate(Eigen::AngleAxisd(6 * M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized()));
    absl::StatusOr<PoseRefinement> refined = RefineModelPose(*o.mesh, depth, Camera(), start);
    ASSERT_THAT(refined.status(), IsOk());
    const Eigen::Isometry3d& found = refined->camera_from_object;
    EXPECT_TRUE(refined->converged);
    if (symmetric) {
      const double mm = 1000 * (found.translation() - truth.translation()).norm();
      const double axis_deg =
          std::acos(std::clamp((found.linear().col(2)).dot(truth.linear().col(2)), -1.0, 1.0)) *
          180 / M_PI;
      std::printf("object %d: centre %.2f mm, axis %.2f deg\n", object, mm, axis_deg);
      EXPECT_LT(mm, 3.0);
      EXPECT_LT(axis_deg, 2.0);
    } else {
      const double before = AverageDistanceMm(*o.mesh, start, truth);
      const double after = AverageDistanceMm(*o.mesh, found, truth);
      std::printf("object %d: ADD %.2f mm -> %.2f mm, fitness %.3f, rmse %.2f mm\n", object, before,
                  after, refined->fitness, 1000 * refined->rmse_m);
      EXPECT_LT(after, 3.0) << "object " << object;
    }
    EXPECT_GT(refined->fitness, 0.9) << "object " << object;
  }
}

TEST_F(AnnotationTest, BadInputsGetClearErrors) {
  MarkerOptions unknown;
  unknown.dictionary = "DICT_9X9_5";
  EXPECT_THAT(
      DetectMarkers((*frames_)[0].rgb_png, Camera(), unknown).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, "unknown marker dictionary 'DICT_9X9_5'"));
  CameraModel small = Camera();
  small.width_px = 320;
  EXPECT_THAT(DetectMarkers((*frames_)[0].rgb_png, small, MarkerOptions()).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "the camera is 320x480"));
  EXPECT_THAT(DetectMarkers("not an image", Camera(), MarkerOptions()).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no PNG or JPEG"));
  // A frame that sees no marker: nothing to estimate the motion from.
  EXPECT_THAT(
      EstimateCameraMotion(Markers(0), {}, Camera(), 0.05, MotionAverage::kJointPnp).status(),
      StatusIs(absl::StatusCode::kFailedPrecondition, "no marker of the first frame is visible"));
  // A pose far off the frame cannot be refined.
  DepthImage depth;
  depth.width_px = Camera().width_px;
  depth.height_px = Camera().height_px;
  depth.depth_m.assign(static_cast<size_t>(depth.width_px) * depth.height_px, 1.0f);
  Eigen::Isometry3d behind = Eigen::Isometry3d::Identity();
  behind.translation() = Eigen::Vector3d(0, 0, -1);
  EXPECT_THAT(
      RefineModelPose(*sequence_->setup().objects[0].mesh, depth, Camera(), behind).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, "not in view"));
}

}  // namespace
}  // namespace afford
