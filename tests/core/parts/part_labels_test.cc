#include "core/geometry/part_labels.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "core/parts/part_label_import.h"
#include "core/render/label_render.h"
#include "sim/demo_models.h"
#include "tests/testing/status_matchers.h"

namespace afford {
namespace {

using ::afford::testing::IsOk;
using ::afford::testing::StatusIs;

// A unit cube's 8 corners, ASCII PLY, with a colour per vertex: the bottom four Grasp green,
// the top four Cut red.
std::string ColouredCubePly(const std::string& top_colour = "255 0 0") {
  std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element face 12\nproperty list uchar int vertex_indices\nend_header\n";
  for (int z = 0; z < 2; ++z) {
    for (int i = 0; i < 4; ++i) {
      const int x = i == 1 || i == 2, y = i >= 2;
      ply += std::to_string(x) + " " + std::to_string(y) + " " + std::to_string(z) + " " +
             (z ? top_colour : std::string("0 250 3")) + "\n";
    }
  }
  ply +=
      "3 0 2 1\n3 0 3 2\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n"
      "3 1 2 6\n3 1 6 5\n3 2 3 7\n3 2 7 6\n3 3 0 4\n3 3 4 7\n";
  return ply;
}

absl::StatusOr<std::vector<PartLabel>> Import(const std::string& bytes, const std::string& format,
                                              const PartLabelSource& source, double scale = 0.1) {
  MeshImportOptions options;
  options.format = format;
  options.scale_to_m = scale;
  absl::StatusOr<ImportedMesh> mesh = ImportMesh(bytes, options);
  if (!mesh.ok()) return mesh.status();
  return ImportPartLabels(bytes, format, scale, mesh->mesh, source);
}

TEST(PartLabelsTest, PaletteIsThePapers) {
  EXPECT_EQ(PartLabelName(PartLabel::kWrapGrasp), "Wrap-grasp");
  EXPECT_EQ(PartLabelColour(PartLabel::kContain), (Rgb{255, 255, 0}));
  EXPECT_EQ(PartLabelColour(PartLabel::kPound), (Rgb{160, 160, 160}));
  EXPECT_EQ(PartLabelColour(PartLabel::kStick), (Rgb{0, 150, 0}));
  EXPECT_EQ(PartLabelColour(PartLabel::kBackground), (Rgb{0, 0, 0}));
  EXPECT_EQ(ParsePartLabel("wrap_grasp"), PartLabel::kWrapGrasp);
  EXPECT_EQ(ParsePartLabel("GRASP"), PartLabel::kGrasp);
  EXPECT_EQ(ParsePartLabel("5"), PartLabel::kScoop);
  EXPECT_EQ(ParsePartLabel("10"), std::nullopt);
  EXPECT_EQ(ParsePartLabel("handle"), std::nullopt);
  EXPECT_EQ(PartLabelFromColour({250, 5, 2}, 8), PartLabel::kCut);
  EXPECT_EQ(PartLabelFromColour({250, 5, 2}, 4), std::nullopt);
}

TEST(PartLabelsTest, VertexColoursBecomeLabelsOfTheWeldedMesh) {
  PartLabelSource source;
  source.kind = PartLabelSource::Kind::kVertexColours;
  absl::StatusOr<std::vector<PartLabel>> labels = Import(ColouredCubePly(), "ply", source);
  ASSERT_THAT(labels.status(), IsOk());
  const auto counts = CountPartLabels(*labels);
  EXPECT_EQ(counts[static_cast<int>(PartLabel::kGrasp)], 4);
  EXPECT_EQ(counts[static_cast<int>(PartLabel::kCut)], 4);
}

TEST(PartLabelsTest, ColourThatIsNoLabelIsRejected) {
  PartLabelSource source;
  source.kind = PartLabelSource::Kind::kVertexColours;
  EXPECT_THAT(Import(ColouredCubePly("90 20 200"), "ply", source).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "(90,20,200)"));
}

TEST(PartLabelsTest, LabelFileMustHaveOneLabelPerFileVertex) {
  PartLabelSource source;
  source.kind = PartLabelSource::Kind::kLabelFile;
  source.label_file = "# cube\ngrasp\ngrasp\ngrasp\n";
  EXPECT_THAT(Import(ColouredCubePly(), "ply", source).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "label file has 3 labels; the mesh file has 8 vertices"));
  source.label_file = "grasp\ngrasp\ngrasp\ngrasp\n9\n9\nNone\nhandle\n";
  EXPECT_THAT(Import(ColouredCubePly(), "ply", source).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "line 8: 'handle'"));
  source.label_file = "grasp\ngrasp\ngrasp\ngrasp\n9\n9\nNone\nscoop\n";
  absl::StatusOr<std::vector<PartLabel>> labels = Import(ColouredCubePly(), "ply", source);
  ASSERT_THAT(labels.status(), IsOk());
  EXPECT_EQ(CountPartLabels(*labels)[static_cast<int>(PartLabel::kNone)], 3);
  EXPECT_EQ(CountPartLabels(*labels)[static_cast<int>(PartLabel::kScoop)], 1);
}

TEST(PartLabelsTest, ObjVertexColoursAndMissingProperty) {
  const std::string obj =
      "v 0 0 0 0 1 0\nv 1 0 0 0 1 0\nv 1 1 0 0 1 0\nv 0 1 0 1 0 1\nv 0 0 1 1 0 1\n"
      "v 1 0 1 1 0 1\nv 1 1 1 1 0 1\nv 0 1 1 1 0 1\n"
      "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
  PartLabelSource source;
  source.kind = PartLabelSource::Kind::kVertexColours;
  absl::StatusOr<std::vector<PartLabel>> labels = Import(obj, "obj", source);
  ASSERT_THAT(labels.status(), IsOk());
  EXPECT_EQ(CountPartLabels(*labels)[static_cast<int>(PartLabel::kGrasp)], 3);
  EXPECT_EQ(CountPartLabels(*labels)[static_cast<int>(PartLabel::kSupport)], 5);
  source.kind = PartLabelSource::Kind::kPlyProperty;
  EXPECT_THAT(Import(ColouredCubePly(), "ply", source).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no property 'label'"));
  EXPECT_THAT(Import(obj, "obj", source).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "OBJ"));
}

// Every demo model survives the round trip through a labelled PLY exactly.
TEST(PartLabelsTest, DemoModelLabelsRoundTripThroughPly) {
  PartLabelSource source;
  source.kind = PartLabelSource::Kind::kPlyProperty;
  int labelled = 0;
  for (const DemoModel& demo : MakeDemoModels()) {
    if (demo.part_labels.empty()) continue;
    ++labelled;
    ASSERT_EQ(demo.part_labels.size(), demo.mesh.vertices.size()) << demo.name;
    const std::string ply = WriteLabelledPlyBinary(demo.mesh, demo.part_labels);
    MeshImportOptions options;
    options.format = "ply";
    absl::StatusOr<ImportedMesh> mesh = ImportMesh(ply, options);
    ASSERT_THAT(mesh.status(), IsOk());
    absl::StatusOr<std::vector<PartLabel>> labels =
        ImportPartLabels(ply, "ply", 1.0, mesh->mesh, source);
    ASSERT_THAT(labels.status(), IsOk()) << demo.name;
    // Welding may merge vertices; the counts per label cannot grow and every label survives.
    const auto before = CountPartLabels(demo.part_labels), after = CountPartLabels(*labels);
    for (int l = 0; l < kPartLabelCount; ++l) {
      EXPECT_LE(after[l], before[l]) << demo.name << " " << l;
      EXPECT_EQ(after[l] > 0, before[l] > 0) << demo.name << " " << l;
    }
  }
  EXPECT_EQ(labelled, 8);  // can, mug, bowl, bottle and the four tools
}

TEST(PartLabelsTest, DemoToolsHaveThePapersParts) {
  auto counts_of = [](const std::string& name) {
    for (const DemoModel& demo : MakeDemoModels()) {
      if (demo.name == name) return CountPartLabels(demo.part_labels);
    }
    return std::array<int, kPartLabelCount>{};
  };
  auto has = [](const std::array<int, kPartLabelCount>& c, PartLabel l) {
    return c[static_cast<int>(l)] > 0;
  };
  EXPECT_TRUE(has(counts_of("mug"), PartLabel::kGrasp));
  EXPECT_TRUE(has(counts_of("mug"), PartLabel::kContain));
  EXPECT_TRUE(has(counts_of("mug"), PartLabel::kWrapGrasp));
  EXPECT_TRUE(has(counts_of("hammer"), PartLabel::kPound));
  EXPECT_TRUE(has(counts_of("knife"), PartLabel::kCut));
  EXPECT_TRUE(has(counts_of("spoon"), PartLabel::kScoop));
  EXPECT_TRUE(has(counts_of("spatula"), PartLabel::kSupport));
}

// A camera 0.5 m in front of two labelled squares, one behind the other.
struct TwoSquares {
  TriangleMesh near_square, far_square;
  std::vector<PartLabel> near_labels, far_labels;
  CameraModel camera = KinectCamera();
  std::vector<LabelledModel> models;

  TwoSquares() {
    near_square = MakeBox({-0.05, -0.05, 0}, {0.05, 0.05, 0.001});  // 10 cm, z 0.5
    far_square = MakeBox({-0.1, -0.1, 0}, {0.1, 0.1, 0.001});       // 20 cm, z 0.7
    near_labels.assign(near_square.vertices.size(), PartLabel::kCut);
    far_labels.assign(far_square.vertices.size(), PartLabel::kGrasp);
    camera.width_px = 200;
    camera.height_px = 200;
    camera.fx_px = camera.fy_px = 500;
    camera.cx_px = camera.cy_px = 100;
    Eigen::Isometry3d near_pose = Eigen::Isometry3d::Identity(), far_pose = near_pose;
    near_pose.translation() = Eigen::Vector3d(0, 0, 0.5);
    far_pose.translation() = Eigen::Vector3d(0, 0, 0.7);
    models = {{&far_square, &far_labels, far_pose}, {&near_square, &near_labels, near_pose}};
  }
};

TEST(LabelRenderTest, RasterisedNearerSurfaceWinsWithExactExtent) {
  TwoSquares scene;
  const LabelImage image =
      RenderLabelImage(scene.models, scene.camera, LabelRenderMode::kRasterize);
  EXPECT_EQ(image.At(100, 100), PartLabel::kCut);
  // The near square spans 500 * 0.05 / 0.5 = 50 px around the centre; the far one 500*0.1/0.7.
  EXPECT_EQ(image.At(100 + 48, 100), PartLabel::kCut);
  EXPECT_EQ(image.At(100 + 52, 100), PartLabel::kGrasp);
  EXPECT_EQ(image.At(100 + 70, 100), PartLabel::kGrasp);
  EXPECT_EQ(image.At(100 + 73, 100), PartLabel::kBackground);
  int cut = 0;
  for (PartLabel l : image.labels) cut += l == PartLabel::kCut;
  EXPECT_NEAR(cut, 100 * 100, 2 * 100 + 4);  // one pixel row/column of rounding per side
}

TEST(LabelRenderTest, PointProjectionDrawsOnlyVerticesFarToNear) {
  TwoSquares scene;
  const LabelImage image =
      RenderLabelImage(scene.models, scene.camera, LabelRenderMode::kPointProjection);
  int drawn = 0;
  for (PartLabel l : image.labels) drawn += l != PartLabel::kBackground;
  // 8 corners per box, corners of the near box in front of nothing of the far one: 16 pixels
  // at most (some share a pixel), and the middle is a hole.
  EXPECT_LE(drawn, 16);
  EXPECT_GE(drawn, 8);
  EXPECT_EQ(image.At(100, 100), PartLabel::kBackground);
  EXPECT_EQ(image.At(150, 150), PartLabel::kCut);  // the near box's corner (+0.05, +0.05)
}

}  // namespace
}  // namespace afford

namespace afford {
namespace {

TEST(LabelIouTest, PoolsPixelsAndCountsBackground) {
  LabelImage truth, predicted;
  truth.width_px = predicted.width_px = 4;
  truth.height_px = predicted.height_px = 1;
  truth.labels = {PartLabel::kBackground, PartLabel::kGrasp, PartLabel::kGrasp, PartLabel::kCut};
  predicted.labels = {PartLabel::kBackground, PartLabel::kGrasp, PartLabel::kCut, PartLabel::kCut};
  LabelIou iou;
  iou.Add(predicted, truth);
  EXPECT_DOUBLE_EQ(iou.Of(PartLabel::kBackground), 1.0);
  EXPECT_DOUBLE_EQ(iou.Of(PartLabel::kGrasp), 0.5);  // 1 common of 2
  EXPECT_DOUBLE_EQ(iou.Of(PartLabel::kCut), 0.5);
  EXPECT_TRUE(std::isnan(iou.Of(PartLabel::kScoop)));
  EXPECT_DOUBLE_EQ(iou.Mean(), 2.0 / 3.0);
  iou.Add(truth, truth);  // pooled: Grasp 3 of 4, Cut 2 of 3
  EXPECT_DOUBLE_EQ(iou.Of(PartLabel::kGrasp), 0.75);
  EXPECT_DOUBLE_EQ(iou.Mean(), (1.0 + 0.75 + 2.0 / 3.0) / 3.0);
}

}  // namespace
}  // namespace afford
