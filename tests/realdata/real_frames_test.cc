// The five real PoseCNN RGB-D frames of YCB objects (../shared/data/scenes/posecnn; depth in
// units of 1/10000 m, the camera's own intrinsics) through the real affordd and afford, with
// the seven YCB meshes of ../shared/data/meshes/ycb registered and labelled. The frames have no
// ground-truth poses, and many of their objects have no mesh here (a drill, a banana, boxes),
// so this suite checks what must hold on any real frame: a table plane facing the camera,
// clusters on it, answers only from registered models with a verification score, a stable pose
// or none, six affordances each; the README reports what is and is not recognised, with the
// overlay pictures this suite writes.

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "tests/testing/server_process.h"
#include "tests/testing/shared_data.h"
#include "tests/testing/suite_set_up.h"

namespace afford {
namespace {

using ::afford::testing::CommandResult;
using ::afford::testing::ServerProcess;
using ::afford::testing::WaitForViewsState;
using nlohmann::json;
namespace fs = std::filesystem;

const std::set<std::string> kYcb = {"YcbMasterChefCan",    "YcbMustardBottle", "YcbTomatoSoupCan",
                                    "ycb_bleach_cleanser", "ycb_bowl",         "ycb_mug",
                                    "ycb_pitcher"};

class PoseCnnFramesTest : public ::testing::TestWithParam<int> {
 protected:
  static void SetUpTestSuite() {
    suite_set_up_.Run([] {
      data_ = afford::testing::SharedDataDir();
      if (!fs::exists(data_ / "scenes" / "posecnn")) return;
      server_ = new ServerProcess("", {"--no-demo-models"});
      ASSERT_TRUE(server_->Start());
      ASSERT_EQ(
          server_->Ctl({"model", "add", (data_ / "meshes/ycb/manifest.csv").string()}).exit_code,
          0);
      ASSERT_EQ(
          server_->Ctl({"label", "import", (data_ / "labels/affordances.json").string()}).exit_code,
          0);
      for (const std::string& name : kYcb)
        ASSERT_EQ(WaitForViewsState(*server_, name, "ready", std::chrono::seconds(120)), "ready")
            << name;
    });
  }
  void SetUp() override { ASSERT_TRUE(suite_set_up_.ok()) << suite_set_up_.failures(); }
  inline static afford::testing::SuiteSetUp suite_set_up_;
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  // `afford recognize` on frame `index` with the PoseCNN camera, the overlay written to `overlay`.
  // Every answer that passed verification is named (--min-confidence 0): these tests check the
  // support, the poses and the affordances of what recognition finds on a real frame; how many
  // of those answers the default confidence gate lets through is bench/real_frames_eval.sh's.
  static CommandResult Recognize(int index, const std::string& overlay) {
    const fs::path dir = data_ / "scenes" / "posecnn";
    char stem[16];
    std::snprintf(stem, sizeof(stem), "%06d", index);
    return server_->Afford(
        {"--json", "recognize", (dir / (std::string(stem) + "-depth.png")).string(), "--fx",
         "1066.778", "--fy", "1067.487", "--cx", "312.9869", "--cy", "241.3109", "--depth-scale",
         "10000", "--rgb", (dir / (std::string(stem) + "-color.png")).string(), "--overlay",
         overlay, "--min-confidence", "0"});
  }
  static fs::path data_;
  static ServerProcess* server_;
};
fs::path PoseCnnFramesTest::data_;
ServerProcess* PoseCnnFramesTest::server_ = nullptr;

TEST_P(PoseCnnFramesTest, TablePlaneClustersAndAnswersFromRegisteredModels) {
  ASSERT_NE(server_, nullptr) << "no " << data_ / "scenes/posecnn"
                              << " (set AFFORD_SHARED_DATA)";
  const std::string overlay =
      (fs::temp_directory_path() / (std::to_string(GetParam()) + "-overlay.png")).string();
  const CommandResult r = Recognize(GetParam(), overlay);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json answer = json::parse(r.out);
  ASSERT_FALSE(answer["support_plane"].is_null());
  // The camera looks down on the table: its normal points up, towards the camera (-y, -z).
  EXPECT_LT(answer["support_plane"]["normal"][1].get<double>(), -0.5);
  EXPECT_GT(answer["support_plane"]["offset_m"].get<double>(), 0.3);
  EXPECT_GE(answer["clusters"].get<int>(), 2);
  EXPECT_LE(answer["objects"].size(), answer["clusters"].get<size_t>());
  for (const json& object : answer["objects"]) {
    EXPECT_EQ(kYcb.count(object["model"]), 1u) << object["model"];
    EXPECT_GE(object["score"].get<double>(), 0.45);
    EXPECT_LE(object["score"].get<double>(), 1.0);
    EXPECT_EQ(object["affordances"].size(), 6u);
    const double z = object["camera_from_object"][2][3];
    EXPECT_GT(z, 0.3);  // in front of the camera, at table distance
    EXPECT_LT(z, 3.0);
  }
  EXPECT_TRUE(fs::exists(overlay));
}

INSTANTIATE_TEST_SUITE_P(Frames, PoseCnnFramesTest, ::testing::Values(1, 2, 3, 4, 5));

// In frames 3 and 4 the objects stand on a chair's writing desk and the floor is the dominant
// plane. Where each object is, is read off the colour images (its box in pixels).
struct SeenObject {
  std::string model;
  int min_x, max_x, min_y, max_y;  // the object's box in the colour image
  std::string available,
      not_available;  // an affordance it has in the pose it stands in, and one it has not
};

class ChairDeskFramesTest : public PoseCnnFramesTest {};

TEST_P(ChairDeskFramesTest, ObjectsOnTheDeskAreFoundStandingOnIt) {
  ASSERT_NE(server_, nullptr) << "no " << data_ / "scenes/posecnn"
                              << " (set AFFORD_SHARED_DATA)";
  const std::map<int, std::vector<SeenObject>> seen = {
      {3,
       {{"ycb_bowl", 335, 535, 260, 410, "liquid-containment", "rollable"},        // upright
        {"YcbTomatoSoupCan", 180, 278, 298, 452, "stackable-onto", "rollable"}}},  // upright
      {4,
       {{"ycb_pitcher", 240, 450, 75, 345, "liquid-containment", "rollable"},
        {"YcbMustardBottle", 338, 441, 243, 445, "unstable", "rollable"}}}};
  const CommandResult r =
      Recognize(GetParam(), (fs::temp_directory_path() / "desk-overlay.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json answer = json::parse(r.out);
  const double floor_offset = answer["support_plane"]["offset_m"];
  for (const SeenObject& object : seen.at(GetParam())) {
    const json* found = nullptr;
    for (const json& o : answer["objects"]) {
      const double x = o["camera_from_object"][0][3], y = o["camera_from_object"][1][3],
                   z = o["camera_from_object"][2][3];
      const double u = 1066.778 * x / z + 312.9869, v = 1067.487 * y / z + 241.3109;
      if (o["model"] == object.model && u >= object.min_x && u <= object.max_x &&
          v >= object.min_y && v <= object.max_y) {
        found = &o;
      }
    }
    ASSERT_NE(found, nullptr) << object.model << " not found in frame " << GetParam() << ": "
                              << r.out;
    // It stands on the desk, 0.6-0.7 m above the floor.
    EXPECT_GT(floor_offset - (*found)["support_plane"]["offset_m"].get<double>(), 0.4)
        << object.model;
    EXPECT_FALSE((*found)["stable_pose"].is_null()) << object.model;
    EXPECT_EQ((*found)["affordances"][object.available]["state"], "available") << object.model;
    EXPECT_NE((*found)["affordances"][object.not_available]["state"], "available") << object.model;
  }
}

INSTANTIATE_TEST_SUITE_P(Frames, ChairDeskFramesTest, ::testing::Values(3, 4));

}  // namespace
}  // namespace afford
