// Furniture on a floor through the real affordd and the real afford CLI: the demo chair and
// table registered with affordctl and labelled as deploy/demo_labels.json says, synthetic
// frames with a Kinect's noise of one of them standing upright on a floor 2-3.5 m from the
// camera, the answers checked against the truth.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "sim/synthetic_scene.h"
#include "tests/testing/answer_json.h"
#include "tests/testing/demo_models_in_server.h"
#include "tests/testing/server_process.h"
#include "tests/testing/suite_set_up.h"

namespace afford {
namespace {

using ::afford::testing::CommandResult;
using ::afford::testing::KnownModel;
using ::afford::testing::RegisterDemoModels;
using ::afford::testing::ServerProcess;
using nlohmann::json;
namespace fs = std::filesystem;

const std::string kDemoLabels = std::string(AFFORD_SOURCE_DIR) + "/deploy/demo_labels.json";
const std::vector<std::string> kModels = {"chair", "table"};

class FloorSceneTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_set_up_.Run([] {
      dir_ = afford::testing::MakeTempDir("afford_floor_");
      server_ = new ServerProcess("", {"--no-demo-models"});
      ASSERT_TRUE(server_->Start());
      std::string error;
      ASSERT_TRUE(RegisterDemoModels(*server_, dir_, kModels, {"--wait"}, &models_, &error))
          << error;
      ASSERT_EQ(server_->Ctl({"label", "import", kDemoLabels}).exit_code, 0);
    });
  }
  void SetUp() override { ASSERT_TRUE(suite_set_up_.ok()) << suite_set_up_.failures(); }
  inline static afford::testing::SuiteSetUp suite_set_up_;
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    fs::remove_all(dir_);
  }

  // The pose whose up is the model's +Z (upright).
  static int Upright(const KnownModel& m) {
    int best = 0;
    for (size_t k = 0; k < m.poses.poses.size(); ++k)
      if (m.poses.poses[k].up.z() > m.poses.poses[best].up.z()) best = static_cast<int>(k);
    return best;
  }

  // `model` upright on a floor, seen from `distance_m` away by a camera 1.2 m above it.
  static json RecognizeOnTheFloor(const KnownModel& model, double distance_m, double yaw,
                                  uint64_t seed, Eigen::Vector3d* centre_in_camera) {
    const int upright = Upright(model);
    std::vector<SceneModel> scene_models = {{&model.mesh, &model.poses}};
    std::vector<PlacedObject> placed = {{0, upright, 0, 0, yaw, 0}};
    SceneOptions options;
    options.seed = seed;
    options.table_half_size_m = 6;  // the floor
    options.look_at = Eigen::Vector3d(0, 0, 0.4);
    options.camera_distance_m = std::hypot(distance_m, 0.8);
    options.camera_elevation_rad = std::atan2(0.8, distance_m);
    auto scene = RenderScene(scene_models, placed, options);
    EXPECT_TRUE(scene.ok()) << scene.status();
    const std::string frame = dir_ + "/floor_" + std::to_string(seed) + ".png";
    std::ofstream(frame, std::ios::binary) << *EncodeDepthPng(scene->depth_mm, 640, 480);
    const BoundingBox box = ComputeBoundingBox(model.mesh.vertices);
    *centre_in_camera = scene->camera_from_object[0] * ((box.min + box.max) / 2);
    const CommandResult r =
        server_->Afford({"--json", "recognize", frame, "--fx", "525", "--fy", "525", "--cx",
                         "319.5", "--cy", "239.5", "--depth-scale", "1000"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out);
  }

  static std::string dir_;
  static ServerProcess* server_;
  static std::vector<KnownModel> models_;
};
std::string FloorSceneTest::dir_;
ServerProcess* FloorSceneTest::server_ = nullptr;
std::vector<KnownModel> FloorSceneTest::models_;

// Twelve frames, 2-3.5 m away, turned differently: every chair answered is the chair where it
// stands, upright and sittable, and at least a third of them are answered (docs/recognition.md
// has the recall over all the shared furniture).
TEST_F(FloorSceneTest, AChairOnTheFloorIsFoundUprightAndSittable) {
  const KnownModel& chair = models_[0].name == "chair" ? models_[0] : models_[1];
  const BoundingBox box = ComputeBoundingBox(chair.mesh.vertices);
  int found = 0;
  for (const double distance : {2.0, 2.5, 3.0, 3.5}) {
    for (const int seed : {1, 2, 3}) {
      const std::string what =
          "at " + std::to_string(distance) + " m, seed " + std::to_string(seed);
      Eigen::Vector3d centre;
      const json answer = RecognizeOnTheFloor(chair, distance, 0.6 + seed, seed, &centre);
      // The floor is the support, 1.2 m below the camera's eye.
      EXPECT_NEAR(answer["support_plane"]["offset_m"].get<double>(), 1.2, 0.05) << what;
      ASSERT_LE(answer["objects"].size(), 1u) << what << answer.dump(1);
      if (answer["objects"].empty()) continue;
      ++found;
      const json& object = answer["objects"][0];
      EXPECT_EQ(object["model"], "chair") << what;
      // Within a tenth of its diameter, the benchmarks' criterion (a Kinect's depth noise is
      // 3 cm at 3.5 m).
      EXPECT_LT(
          (afford::testing::CameraFromObject(object) * ((box.min + box.max) / 2) - centre).norm(),
          0.1 * (box.max - box.min).norm())
          << what;
      ASSERT_FALSE(object["stable_pose"].is_null()) << what;
      EXPECT_EQ(object["stable_pose"].get<int>(), Upright(chair)) << what;
      EXPECT_EQ(object["affordances"]["sittable"]["state"], "available") << what;
      EXPECT_EQ(object["affordances"]["sittable"]["source"], "label") << what;
    }
  }
  EXPECT_GE(found, 4);
}

}  // namespace
}  // namespace afford
