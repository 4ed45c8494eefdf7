// Verification against the frame: a model where the sensor saw it is supported, a model in
// front of what the sensor saw violates free space, a model behind something nearer is
// occluded and neither helps nor hurts. Exact frames from the rasteriser, no noise.

#include "core/recognition/verification.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/geometry/primitives.h"
#include "core/recognition/recognition_options.h"
#include "core/render/rasterizer.h"
#include "sim/synthetic_scene.h"

namespace afford {
namespace {

constexpr int kTable = 1, kBox = 2, kCan = 3;

struct Frame {
  OrganizedCloud cloud;
  std::vector<int32_t> object;  // per pixel
};

Eigen::Isometry3d At(double x, double y) {
  return Eigen::Isometry3d(Eigen::Translation3d(x, y, 0));
}

// The camera 0.9 m from the origin, 40 degrees above the table, looking along +y.
Eigen::Isometry3d Camera() {
  return CameraLookingAt(Eigen::Vector3d(0, -0.69, 0.58), Eigen::Vector3d(0, 0, 0));
}

const TriangleMesh& Can() {
  static const TriangleMesh can = MakeCylinder(0.033, 0.12, 40);
  return can;
}

Frame Render(const std::vector<std::pair<const TriangleMesh*, Eigen::Isometry3d>>& objects) {
  const CameraModel camera = KinectCamera();
  RenderBuffers buffers;
  buffers.Reset(camera.width_px, camera.height_px);
  RasterizeMesh(MakeBox({-0.6, -0.6, -0.03}, {0.6, 0.6, 0}), Camera(), camera, kTable, buffers);
  for (size_t i = 0; i < objects.size(); ++i) {
    RasterizeMesh(*objects[i].first, Camera() * objects[i].second, camera,
                  static_cast<int32_t>(kBox + i), buffers);
  }
  DepthImage depth{camera.width_px, camera.height_px, buffers.depth_m, 0};
  for (float& z : depth.depth_m) z = z > 0 ? z : NAN;
  Frame frame;
  frame.cloud = BackProject(depth, {camera.width_px,
                                    camera.height_px,
                                    camera.fx_px,
                                    camera.fy_px,
                                    camera.cx_px,
                                    camera.cy_px,
                                    {}});
  frame.object = buffers.object;
  return frame;
}

// The model's surface the camera sees when it stands alone at `world_from_model`.
std::vector<Eigen::Vector3f> VisibleAlone(const TriangleMesh& mesh,
                                          const Eigen::Isometry3d& world_from_model) {
  const Frame alone = Render({{&mesh, world_from_model}});
  std::vector<Eigen::Vector3f> out;
  for (size_t i = 0; i < alone.object.size(); i += 3) {
    if (alone.object[i] == kBox) out.push_back(alone.cloud.points[i]);
  }
  return out;
}

std::vector<Eigen::Vector3f> PixelsOf(const Frame& frame, int32_t object) {
  std::vector<Eigen::Vector3f> out;
  for (size_t i = 0; i < frame.object.size(); ++i) {
    if (frame.object[i] == object) out.push_back(frame.cloud.points[i]);
  }
  return out;
}

TEST(FrameVerificationTest, TheTruePoseIsSupportedAndExplainsTheCluster) {
  const Frame frame = Render({{&Can(), At(0, 0)}});
  const NearestPoints cluster(PixelsOf(frame, kBox));
  const FrameVerification v = VerifyInFrame(frame.cloud, cluster, VisibleAlone(Can(), At(0, 0)));
  EXPECT_EQ(v.violated, 0);
  EXPECT_GT(v.supported, 500);
  EXPECT_DOUBLE_EQ(v.precision, 1.0);
  EXPECT_GT(v.recall, 0.99);
  EXPECT_LT(v.rmse_m, 0.003);
}

TEST(FrameVerificationTest, AModelWhereTheTableShowsViolatesFreeSpace) {
  // A can seen where there is none, 10 cm to the side: the table shows behind it.
  const Frame frame = Render({{&Can(), At(0, 0)}});
  const NearestPoints cluster(PixelsOf(frame, kBox));
  const FrameVerification v = VerifyInFrame(frame.cloud, cluster, VisibleAlone(Can(), At(0.1, 0)));
  EXPECT_GT(v.violated, 500);
  EXPECT_LT(v.supported * 10, v.violated);  // only its bottom rim meets the table's depth
  EXPECT_DOUBLE_EQ(v.recall, 0.0);
  EXPECT_DOUBLE_EQ(v.score, 0.0);
}

TEST(FrameVerificationTest, ATallerModelOnAShortObjectViolatesAboveIt) {
  // A 20 cm cylinder on the 12 cm can: its lower part is supported, its top stands where the
  // table shows behind it (the can's top face lies inside it and is not explained either).
  const TriangleMesh tall = MakeCylinder(0.033, 0.20, 40);
  const Frame frame = Render({{&Can(), At(0, 0)}});
  const NearestPoints cluster(PixelsOf(frame, kBox));
  const FrameVerification right =
      VerifyInFrame(frame.cloud, cluster, VisibleAlone(Can(), At(0, 0)));
  const FrameVerification wrong = VerifyInFrame(frame.cloud, cluster, VisibleAlone(tall, At(0, 0)));
  EXPECT_GT(wrong.violated, 100);
  EXPECT_LT(wrong.precision, 0.8);
  EXPECT_DOUBLE_EQ(right.precision, 1.0);
  EXPECT_LT(wrong.score, right.score - 0.1);
}

TEST(FrameVerificationTest, APartlyHiddenModelIsNotPunishedForWhatIsHidden) {
  // A box in front hides the can's lower part: those model points are occluded, not violated.
  const TriangleMesh box = MakeBox({-0.08, -0.03, 0}, {0.08, 0.03, 0.08});
  const Frame frame = Render({{&box, At(0, -0.12)}, {&Can(), At(0, 0)}});
  const NearestPoints cluster(PixelsOf(frame, kCan));
  const FrameVerification v = VerifyInFrame(frame.cloud, cluster, VisibleAlone(Can(), At(0, 0)));
  EXPECT_GT(v.occluded, 100);
  EXPECT_EQ(v.violated, 0);
  EXPECT_DOUBLE_EQ(v.precision, 1.0);
  EXPECT_GT(v.score, 0.95);
}

TEST(FrameVerificationTest, AModelSunkIntoTheTableViolatesIt) {
  // A 20 cm cylinder sunk 8 cm into the table, its top where the 12 cm can's is: the table
  // hides its lower part, which only the support check finds impossible.
  const Frame frame = Render({{&Can(), At(0, 0)}});
  const NearestPoints cluster(PixelsOf(frame, kBox));
  std::vector<uint8_t> table_pixels(frame.object.size());
  for (size_t i = 0; i < table_pixels.size(); ++i) table_pixels[i] = frame.object[i] == kTable;
  SupportSurface table;
  table.pixels = &table_pixels;
  table.normal = (Camera().linear() * Eigen::Vector3d::UnitZ()).cast<float>();
  table.offset_m = -table.normal.dot(Camera().translation().cast<float>());
  // The sunk model's surface as the camera would see it with no table in the way.
  const TriangleMesh tall = MakeCylinder(0.033, 0.20, 40);
  const CameraModel camera = KinectCamera();
  RenderBuffers buffers;
  buffers.Reset(camera.width_px, camera.height_px);
  RasterizeMesh(tall, Camera() * Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.08)), camera, kBox,
                buffers);
  std::vector<Eigen::Vector3f> sunk;
  for (size_t i = 0; i < buffers.object.size(); i += 3) {
    if (buffers.object[i] != kBox) continue;
    const float z = buffers.depth_m[i];
    const float x = static_cast<float>(i % camera.width_px),
                y = static_cast<float>(i / camera.width_px);
    sunk.emplace_back((x - camera.cx_px) * z / camera.fx_px, (y - camera.cy_px) * z / camera.fy_px,
                      z);
  }
  const FrameVerification unchecked = VerifyInFrame(frame.cloud, cluster, sunk);
  const FrameVerification checked = VerifyInFrame(frame.cloud, cluster, sunk, {}, &table);
  EXPECT_DOUBLE_EQ(unchecked.precision, 1.0);  // what is below the table is merely hidden
  EXPECT_GT(checked.violated, 100);
  EXPECT_LT(checked.precision, 0.85);  // 6 of its 20 cm are more than 2 cm under the table
  // The true pose loses nothing by the check.
  const FrameVerification right =
      VerifyInFrame(frame.cloud, cluster, VisibleAlone(Can(), At(0, 0)), {}, &table);
  EXPECT_EQ(right.violated, 0);
  EXPECT_EQ(right.on_support, 0);
  EXPECT_DOUBLE_EQ(right.precision, 1.0);
}

TEST(FrameVerificationTest, AModelConfirmedOnlyBySurfaceAroundItsClusterIsNot) {
  // A fragment of a larger surface (a 30 x 30 pixel patch of a box's face) as the cluster, and
  // a model lying on the face over 60 x 60 pixels: the frame sees all of it, but three quarters
  // only on pixels that are not the cluster's.
  const TriangleMesh box = MakeBox({-0.15, -0.05, 0}, {0.15, 0.05, 0.2});
  const Frame frame = Render({{&box, At(0, 0)}});
  const CameraModel camera = KinectCamera();
  const Eigen::Vector3d centre = Camera() * Eigen::Vector3d(0, -0.05, 0.1);  // on the front face
  const int u = static_cast<int>(camera.fx_px * centre.x() / centre.z() + camera.cx_px);
  const int v = static_cast<int>(camera.fy_px * centre.y() / centre.z() + camera.cy_px);
  std::vector<int> piece_of(frame.object.size(), -1);
  std::vector<Eigen::Vector3f> fragment, model;
  for (int y = v - 30; y < v + 30; ++y) {
    for (int x = u - 30; x < u + 30; ++x) {
      const size_t i = static_cast<size_t>(y) * camera.width_px + x;
      ASSERT_EQ(frame.object[i], kBox);
      if (std::abs(x - u) < 15 && std::abs(y - v) < 15) {
        piece_of[i] = 0;
        fragment.push_back(frame.cloud.points[i]);
      }
      if ((x + y) % 3 == 0) model.push_back(frame.cloud.points[i]);
    }
  }
  const NearestPoints cluster(fragment);
  const OwnPixels own{&piece_of, 0};
  const FrameVerification unchecked = VerifyInFrame(frame.cloud, cluster, model);
  const FrameVerification checked = VerifyInFrame(frame.cloud, cluster, model, {}, nullptr, &own);
  EXPECT_DOUBLE_EQ(unchecked.precision, 1.0);
  EXPECT_EQ(checked.supported + checked.elsewhere, unchecked.supported);
  EXPECT_GT(checked.elsewhere, 2 * checked.supported);
  EXPECT_LT(checked.precision,
            0.35);  // 16^2 / 60^2 = 0.07 seen on the patch and its 1-pixel rim, and more
  // A can on the table, its pixels its own: nothing of it is elsewhere, its bottom rim is seen
  // on the table it stands on.
  const Frame can_frame = Render({{&Can(), At(0, 0)}});
  std::vector<int> can_pixels(can_frame.object.size(), -1);
  std::vector<uint8_t> table_pixels(can_frame.object.size());
  for (size_t i = 0; i < can_pixels.size(); ++i) {
    if (can_frame.object[i] == kBox) can_pixels[i] = 0;
    table_pixels[i] = can_frame.object[i] == kTable;
  }
  SupportSurface table;
  table.pixels = &table_pixels;
  table.normal = (Camera().linear() * Eigen::Vector3d::UnitZ()).cast<float>();
  table.offset_m = -table.normal.dot(Camera().translation().cast<float>());
  const OwnPixels can_own{&can_pixels, 0};
  const FrameVerification right =
      VerifyInFrame(can_frame.cloud, NearestPoints(PixelsOf(can_frame, kBox)),
                    VisibleAlone(Can(), At(0, 0)), {}, &table, &can_own);
  EXPECT_EQ(right.elsewhere, 0);
  EXPECT_EQ(right.violated, 0);
  EXPECT_DOUBLE_EQ(right.precision, 1.0);
}

TEST(FrameVerificationTest, CountingWithoutRmseGivesTheSameScoreAndExplainedRmseTheRmse) {
  // A can 14 mm off its true place: some cluster points are explained, some not.
  const Frame frame = Render({{&Can(), At(0, 0)}});
  const NearestPoints cluster(PixelsOf(frame, kBox));
  const std::vector<Eigen::Vector3f> model = VisibleAlone(Can(), At(0.012, 0.008));
  FrameVerificationOptions counting;
  counting.rmse = false;
  const FrameVerification measured = VerifyInFrame(frame.cloud, cluster, model);
  const FrameVerification counted = VerifyInFrame(frame.cloud, cluster, model, counting);
  ASSERT_GT(measured.recall, 0.3);
  ASSERT_LT(measured.recall, 0.99);
  EXPECT_EQ(counted.recall, measured.recall);
  EXPECT_EQ(counted.score, measured.score);
  EXPECT_EQ(counted.rmse_m, 0.0);
  EXPECT_GT(measured.rmse_m, 0.002);
  EXPECT_EQ(ExplainedRmse(cluster, model), measured.rmse_m);
  EXPECT_EQ(ExplainedRmse(cluster, {}), 0.0);
}

TEST(FrameVerificationTest, NoCameraOrNoPointsScoresNothing) {
  const Frame frame = Render({{&Can(), At(0, 0)}});
  const NearestPoints cluster(PixelsOf(frame, kBox));
  OrganizedCloud without_camera = frame.cloud;
  without_camera.camera = {};
  EXPECT_DOUBLE_EQ(VerifyInFrame(without_camera, cluster, VisibleAlone(Can(), At(0, 0))).score,
                   0.0);
  EXPECT_DOUBLE_EQ(VerifyInFrame(frame.cloud, cluster, {}).score, 0.0);
}

// The cap of a sphere of radius `r` a camera 1 m away sees (points 2 mm apart), with a
// Kinect-like wobble of +-1.5 mm along the rays.
std::vector<Eigen::Vector3f> SphereCap(float r, float wobble) {
  std::vector<Eigen::Vector3f> out;
  const Eigen::Vector3f centre(0.05f, -0.02f, 1.0f);
  int i = 0;
  for (float x = -r; x <= r; x += 0.002f) {
    for (float y = -r; y <= r; y += 0.002f) {
      const float d = r * r - x * x - y * y;
      if (d <= 0) continue;
      const float noise = wobble * std::sin(static_cast<float>(++i) * 12.9898f);
      out.push_back(centre + Eigen::Vector3f(x, y, -std::sqrt(d) + noise));
    }
  }
  return out;
}

TEST(FittedScaleTest, TheObjectsOwnModelFitsAtItsSizeAndAnotherSizeDoesNot) {
  const std::vector<Eigen::Vector3f> seen = SphereCap(0.12f, 0);
  // The 24 cm ball's model on its own cap: 1; on a 22 cm ball's cap (moved by ICP so that it
  // hugs it, here: centred where the cap is): about 11/12.
  EXPECT_NEAR(FittedScale(SphereCap(0.12f, 0.0015f), seen, 0.03f), 1.0, 0.01);
  const double smaller = FittedScale(SphereCap(0.11f, 0.0015f), seen, 0.03f);
  EXPECT_NEAR(smaller, 11.0 / 12.0, 0.02);
  EXPECT_GT(std::abs(smaller - 1), AcceptanceOptions().max_scale_error);
  // A ball a fifth larger.
  EXPECT_GT(FittedScale(SphereCap(0.144f, 0.0015f), seen, 0.03f),
            1 + AcceptanceOptions().max_scale_error);
  // Too few points to say: 1.
  EXPECT_EQ(FittedScale({seen.begin(), seen.begin() + 10}, seen, 0.03f), 1.0);
}

}  // namespace
}  // namespace afford
