#include "core/recognition/colour_check.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "core/stable_poses/model_analysis.h"
#include "sim/synthetic_scene.h"

namespace afford {
namespace {

constexpr Rgb kRed{200, 40, 40}, kBlue{40, 60, 200};

struct Analysed {
  TriangleMesh mesh;
  StablePoseResult poses;
};

Analysed Analyse(const TriangleMesh& mesh) {
  ModelAnalysisOptions options;
  options.import.format = "ply";
  auto analysis = AnalyzeModel(WritePlyBinary(mesh), options);
  EXPECT_TRUE(analysis.ok()) << analysis.status();
  return {analysis->imported.mesh, analysis->stable};
}

int PoseWithUp(const StablePoseResult& poses, const Eigen::Vector3d& up) {
  for (size_t i = 0; i < poses.poses.size(); ++i) {
    if (poses.poses[i].up.normalized().dot(up) > 0.98) return static_cast<int>(i);
  }
  return -1;
}

// A red tin standing upright before a Kinect-like camera 0.9 m away, rendered without noise.
class ColourCheckTest : public ::testing::Test {
 protected:
  void SetUp() override {
    tin_ = Analyse(MakeCylinder(0.04, 0.12, 48));
    upright_ = PoseWithUp(tin_.poses, {0, 0, 1});
    ASSERT_GE(upright_, 0);
    painted_.assign(tin_.mesh.faces.size(), kRed);
    vertex_colours_.assign(tin_.mesh.vertices.size(), kRed);
    options_.noise.enabled = false;
  }

  SyntheticScene Render(const std::vector<SceneModel>& models,
                        const std::vector<PlacedObject>& placed) const {
    auto scene = RenderScene(models, placed, options_);
    EXPECT_TRUE(scene.ok()) << scene.status();
    return *scene;
  }

  ColourAgreement Check(const SyntheticScene& scene, const std::vector<Rgb>& vertex_colours) const {
    return MeasureColourAgreement(tin_.mesh, vertex_colours, scene.camera_from_object[0],
                                  options_.camera, scene.depth, 0.0028, scene.colour);
  }

  Analysed tin_;
  int upright_ = -1;
  std::vector<Rgb> painted_;         // per face, for the frame
  std::vector<Rgb> vertex_colours_;  // the model's
  SceneOptions options_;
};

TEST_F(ColourCheckTest, TheModelsOwnColoursAgreeInItsLitAndShadedParts) {
  const SyntheticScene scene =
      Render({{&tin_.mesh, &tin_.poses, &painted_}}, {{0, upright_, 0, 0, 0.3, 0}});
  const ColourAgreement colour = Check(scene, vertex_colours_);
  EXPECT_TRUE(colour.measured(ColourCheckOptions{}));
  EXPECT_GT(colour.compared, 1000);
  // Shading spans 0.25-1 of the colour across the tin's side; chromaticity keeps.
  EXPECT_EQ(colour.agreeing, colour.compared);
}

TEST_F(ColourCheckTest, ALookAlikeOfAnotherColourDisagrees) {
  const std::vector<Rgb> blue(tin_.mesh.faces.size(), kBlue);
  const SyntheticScene scene =
      Render({{&tin_.mesh, &tin_.poses, &blue}}, {{0, upright_, 0, 0, 0.3, 0}});
  const ColourAgreement colour = Check(scene, vertex_colours_);
  EXPECT_GT(colour.compared, 1000);
  EXPECT_EQ(colour.agreeing, 0);
  EXPECT_DOUBLE_EQ(colour.share(), 0);
}

TEST_F(ColourCheckTest, WhatStandsInFrontIsNotCompared) {
  // A grey box between the camera (towards -y) and the tin hides its lower part.
  const Analysed box = Analyse(MakeBox({-0.06, -0.01, 0}, {0.06, 0.01, 0.1}));
  const int flat = PoseWithUp(box.poses, {0, 0, 1});
  ASSERT_GE(flat, 0);
  const SyntheticScene alone =
      Render({{&tin_.mesh, &tin_.poses, &painted_}}, {{0, upright_, 0, 0, 0.3, 0}});
  const SyntheticScene hidden =
      Render({{&tin_.mesh, &tin_.poses, &painted_}, {&box.mesh, &box.poses, nullptr}},
             {{0, upright_, 0, 0, 0.3, 0}, {1, flat, 0, -0.075, 0, 0}});
  const ColourAgreement seen = Check(alone, vertex_colours_),
                        behind = Check(hidden, vertex_colours_);
  EXPECT_LT(behind.compared, seen.compared * 0.8);
  EXPECT_GT(behind.compared, 200);
  EXPECT_EQ(behind.agreeing, behind.compared);
}

TEST_F(ColourCheckTest, ADarkModelOrTooFewPixelsMeasureNothing) {
  const std::vector<Rgb> black(tin_.mesh.faces.size(), Rgb{5, 5, 5});
  const SyntheticScene scene =
      Render({{&tin_.mesh, &tin_.poses, &black}}, {{0, upright_, 0, 0, 0.3, 0}});
  const ColourAgreement dark = Check(scene, black);
  EXPECT_EQ(dark.compared, 0);
  EXPECT_FALSE(dark.measured(ColourCheckOptions{}));
  // The model 30 cm off where the tin stands: its pixels see the table, a metre behind.
  SyntheticScene moved =
      Render({{&tin_.mesh, &tin_.poses, &painted_}}, {{0, upright_, 0, 0, 0.3, 0}});
  moved.camera_from_object[0].translation() += Eigen::Vector3d(0.3, 0, 0);
  EXPECT_FALSE(Check(moved, vertex_colours_).measured(ColourCheckOptions{}));
}

}  // namespace
}  // namespace afford
