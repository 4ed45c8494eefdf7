// Stacked objects: one cluster, split where its outline changes width, and each object found.

#include "core/recognition/stacking.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/geometry/camera.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "core/recognition/frame_recognition.h"
#include "core/render/rasterizer.h"
#include "core/stable_poses/model_analysis.h"
#include "tests/testing/suite_set_up.h"

namespace afford {
namespace {

using recognition_internal::StackingHeight;

constexpr double kWideRadius = 0.05, kWideHeight = 0.14;      // a master chef can
constexpr double kNarrowRadius = 0.033, kNarrowHeight = 0.1;  // a soup can

// Objects standing upright on each other at the table's centre (z = 0), seen by a Kinect 0.9 m
// away and 30 degrees above the table, or, `beside_x` given, side by side on the table at
// those x. `table_from_model`: how each stands on its base (none: as it is, its base at z = 0).
struct Stack {
  OrganizedCloud cloud;
  SceneSegmentation segmentation;
  std::vector<Eigen::Isometry3d> camera_from_object;
};
Stack RenderStack(const std::vector<TriangleMesh>& bottom_to_top,
                  const std::vector<double>& heights,
                  std::vector<Eigen::Isometry3d> table_from_model = {},
                  const std::vector<double>& beside_x = {}) {
  table_from_model.resize(bottom_to_top.size(), Eigen::Isometry3d::Identity());
  Stack stack;
  const Eigen::Isometry3d camera_from_world =
      CameraLookingAt(Eigen::Vector3d(0, -0.78, 0.55), Eigen::Vector3d(0, 0, 0.1));
  const CameraModel camera = KinectCamera();
  RenderBuffers buffers;
  buffers.Reset(camera.width_px, camera.height_px);
  RasterizeMesh(MakeBox({-0.6, -0.6, -0.03}, {0.6, 0.6, 0}), camera_from_world, camera, 0, buffers);
  double z = 0;
  for (size_t i = 0; i < bottom_to_top.size(); ++i) {
    Eigen::Isometry3d world_from_table = Eigen::Isometry3d::Identity();
    world_from_table.translation() =
        beside_x.empty() ? Eigen::Vector3d(0, 0, z) : Eigen::Vector3d(beside_x[i], 0, 0);
    stack.camera_from_object.push_back(camera_from_world * world_from_table * table_from_model[i]);
    RasterizeMesh(bottom_to_top[i], stack.camera_from_object.back(), camera,
                  static_cast<int>(i) + 1, buffers);
    z += heights[i];
  }
  DepthImage depth{camera.width_px, camera.height_px, buffers.depth_m, 0};
  for (float& d : depth.depth_m) d = d > 0 ? d : NAN;
  stack.cloud = BackProject(depth, camera);
  auto segmentation = SegmentScene(stack.cloud);
  EXPECT_TRUE(segmentation.ok()) << segmentation.status();
  if (segmentation.ok()) stack.segmentation = *std::move(segmentation);
  return stack;
}

// The height a cluster of the given cylinders, stacked, may be cut at.
std::optional<float> HeightOfStack(const std::vector<std::pair<double, double>>& radius_height) {
  std::vector<TriangleMesh> meshes;
  std::vector<double> heights;
  for (const auto& [radius, height] : radius_height) {
    meshes.push_back(MakeCylinder(radius, height, 48));
    heights.push_back(height);
  }
  const Stack stack = RenderStack(meshes, heights);
  EXPECT_EQ(stack.segmentation.clusters.size(), 1u);
  if (stack.segmentation.clusters.size() != 1) return std::nullopt;
  return StackingHeight(stack.cloud, stack.segmentation.clusters[0], stack.segmentation.plane, 1,
                        {});
}

// Within one slice of the outline.
const double kSlice = StackingOptions().slice_m + 1e-6;

TEST(StackingHeightTest, AStackStepsInWidthWhereTheLowerCanEnds) {
  const std::optional<float> narrow_on_wide =
      HeightOfStack({{kWideRadius, kWideHeight}, {kNarrowRadius, kNarrowHeight}});
  ASSERT_TRUE(narrow_on_wide.has_value());
  EXPECT_NEAR(*narrow_on_wide, kWideHeight, kSlice);
  const std::optional<float> wide_on_narrow =
      HeightOfStack({{kNarrowRadius, kNarrowHeight}, {kWideRadius, kWideHeight}});
  ASSERT_TRUE(wide_on_narrow.has_value());
  EXPECT_NEAR(*wide_on_narrow, kNarrowHeight, kSlice);
}

TEST(StackingHeightTest, AShortCanBesideATallOneGivesNone) {
  // Touching: one cluster, whose outline narrows where the short can ends, on one side only.
  const Stack beside = RenderStack({MakeCylinder(kWideRadius, kWideHeight, 48),
                                    MakeCylinder(kNarrowRadius, kWideHeight + kNarrowHeight, 48)},
                                   {kWideHeight, kWideHeight + kNarrowHeight}, {},
                                   {-kWideRadius - 0.002, kNarrowRadius + 0.002});
  ASSERT_EQ(beside.segmentation.clusters.size(), 1u);
  EXPECT_FALSE(StackingHeight(beside.cloud, beside.segmentation.clusters[0],
                              beside.segmentation.plane, 1, {})
                   .has_value());
}

TEST(StackingHeightTest, OneCanOrTwoAsWideGiveNone) {
  EXPECT_FALSE(HeightOfStack({{kWideRadius, kWideHeight}}).has_value());
  EXPECT_FALSE(HeightOfStack({{kWideRadius, kWideHeight}, {kWideRadius, kWideHeight}}).has_value());
}

// Three cans registered: the two of the stack and a tall one as wide as the lower, which fits
// the whole stack but for the narrower top.
class StackRecognitionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_set_up_.Run([] {
      for (const double height : {kWideHeight, kNarrowHeight, kWideHeight + kNarrowHeight}) {
        const double radius = height == kNarrowHeight ? kNarrowRadius : kWideRadius;
        ModelAnalysisOptions options;
        options.import.format = "ply";
        auto analysis = AnalyzeModel(WritePlyBinary(MakeCylinder(radius, height, 48)), options);
        ASSERT_TRUE(analysis.ok()) << analysis.status();
        meshes_.push_back(analysis->imported.mesh);
        analyses_.push_back(*analysis);
        auto views = RenderModelViews(meshes_.back());
        ASSERT_TRUE(views.ok()) << views.status();
        views_.push_back(*views);
      }
      for (size_t m = 0; m < meshes_.size(); ++m) {
        RecognitionModel model{&views_[m], {}, {}};
        for (const auto& pose : analyses_[m].stable.poses) {
          model.stable_ups.push_back(pose.up);
          model.stable_probabilities.push_back(pose.probability);
        }
        models_.push_back(model);
      }
    });
  }
  void SetUp() override { ASSERT_TRUE(suite_set_up_.ok()) << suite_set_up_.failures(); }
  inline static afford::testing::SuiteSetUp suite_set_up_;
  // How model `m` stands on its base (its up the cylinder's axis).
  static Eigen::Isometry3d Upright(int m) {
    for (const auto& pose : analyses_[m].stable.poses) {
      if (pose.up.z() > 0.99) return pose.table_from_model;
    }
    ADD_FAILURE() << "model " << m << " has no upright pose";
    return Eigen::Isometry3d::Identity();
  }
  static std::vector<TriangleMesh> meshes_;
  static std::vector<ModelAnalysis> analyses_;
  static std::vector<ModelViews> views_;
  static std::vector<RecognitionModel> models_;
};
std::vector<TriangleMesh> StackRecognitionTest::meshes_;
std::vector<ModelAnalysis> StackRecognitionTest::analyses_;
std::vector<ModelViews> StackRecognitionTest::views_;
std::vector<RecognitionModel> StackRecognitionTest::models_;

TEST_F(StackRecognitionTest, ASoupCanOnAWiderCanIsFoundAsTwo) {
  const Stack stack =
      RenderStack({meshes_[0], meshes_[1]}, {kWideHeight, kNarrowHeight}, {Upright(0), Upright(1)});
  ASSERT_EQ(stack.segmentation.clusters.size(), 1u);
  // Tried as one object only, the cluster gets no answer or the tall can.
  RecognitionOptions whole_only;
  whole_only.stacking.below_confidence = 0;
  auto whole = RecognizeClusters(stack.cloud, stack.segmentation, models_, whole_only);
  ASSERT_TRUE(whole.ok()) << whole.status();
  ASSERT_LE(whole->size(), 1u);
  if (!whole->empty()) {
    EXPECT_EQ((*whole)[0].model, 2);
  }

  auto found = RecognizeClusters(stack.cloud, stack.segmentation, models_, {});
  ASSERT_TRUE(found.ok()) << found.status();
  ASSERT_EQ(found->size(), 2u);
  EXPECT_NE((*found)[0].model, (*found)[1].model);
  for (const ObjectHypothesis& h : *found) {
    ASSERT_TRUE(h.model == 0 || h.model == 1) << h.model;
    // At its place: its box's centre (a can upside down is as right).
    const BoundingBox box = ComputeBoundingBox(meshes_[h.model].vertices);
    const Eigen::Vector3d centre = (box.min + box.max) / 2;
    EXPECT_LT((h.camera_from_object * centre - stack.camera_from_object[h.model] * centre).norm(),
              0.01)
        << "model " << h.model;
    // Each measured at its own size on its own pixels, the other can's left out.
    EXPECT_NEAR(h.fitted_scale, 1.0, 0.03) << "model " << h.model;
    EXPECT_LT(h.pixels.size(), stack.segmentation.clusters[0].size());
  }
}

// Two of the same can show no step in the outline. Registered beside the cans, a tall
// narrower cylinder fits the whole stack loosely (a bottle on a can-on-can, as in recall_eval's
// stacked frames), so the cluster is no touching pair that a can's fit would split. Cut where
// the can ends (StackingOptions::by_size), both cans are found at their places; without that
// cut, one object at most.
TEST_F(StackRecognitionTest, ACanOnTheSameCanIsFoundAsTwo) {
  const Stack stack =
      RenderStack({meshes_[0], meshes_[0]}, {kWideHeight, kWideHeight}, {Upright(0), Upright(0)});
  ASSERT_EQ(stack.segmentation.clusters.size(), 1u);
  ModelAnalysisOptions import;
  import.import.format = "ply";
  auto bottle =
      AnalyzeModel(WritePlyBinary(MakeCylinder(0.8 * kWideRadius, 2 * kWideHeight, 48)), import);
  ASSERT_TRUE(bottle.ok()) << bottle.status();
  auto bottle_views = RenderModelViews(bottle->imported.mesh);
  ASSERT_TRUE(bottle_views.ok()) << bottle_views.status();
  RecognitionModel tall{&*bottle_views, {}, {}};
  for (const auto& pose : bottle->stable.poses) {
    tall.stable_ups.push_back(pose.up);
    tall.stable_probabilities.push_back(pose.probability);
  }
  const std::vector<RecognitionModel> cans = {models_[0], models_[1], tall};
  auto whole = RecognizeClusters(stack.cloud, stack.segmentation, cans, {});  // by step only
  ASSERT_TRUE(whole.ok()) << whole.status();
  EXPECT_LE(whole->size(), 1u);

  RecognitionOptions by_size;
  by_size.stacking.by_size = true;
  auto found = RecognizeClusters(stack.cloud, stack.segmentation, cans, by_size);
  ASSERT_TRUE(found.ok()) << found.status();
  ASSERT_EQ(found->size(), 2u);
  const BoundingBox box = ComputeBoundingBox(meshes_[0].vertices);
  const Eigen::Vector3d centre = (box.min + box.max) / 2;
  std::vector<double> heights;  // of each answer's centre over the table, lowest first
  for (const ObjectHypothesis& h : *found) {
    EXPECT_EQ(h.model, 0) << "score " << h.score;
    const Eigen::Vector3d at = h.camera_from_object * centre;
    const double lower = (at - stack.camera_from_object[0] * centre).norm();
    const double upper = (at - stack.camera_from_object[1] * centre).norm();
    EXPECT_LT(std::min(lower, upper), 0.01);
    heights.push_back(lower < upper ? 0 : 1);
  }
  std::sort(heights.begin(), heights.end());
  EXPECT_EQ(heights, (std::vector<double>{0, 1})) << "both answers on the same can";
}

}  // namespace
}  // namespace afford
