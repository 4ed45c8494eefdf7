// The five real PoseCNN RGB-D frames of YCB objects (../shared/data/scenes/posecnn; depth in
// units of 1/10000 m, the camera's own intrinsics) through the real affordd and afford, with
// the seven YCB meshes of ../shared/data/meshes/ycb registered and labelled. The frames have no
// ground-truth poses, and many of their objects have no mesh here (a drill, a banana, boxes),
// so this suite checks what must hold on any real frame: a table plane facing the camera,
// clusters on it, answers only from registered models with a verification score, a stable pose
// or none, six affordances each; the README reports what is and is not recognised, with the
// overlay pictures this suite writes.

#include <chrono>
#include <filesystem>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/testing/server_process.h"
#include "tests/testing/shared_data.h"

namespace afford {
namespace {

using ::afford::testing::CommandResult;
using ::afford::testing::ServerProcess;
using nlohmann::json;
namespace fs = std::filesystem;

const std::set<std::string> kYcb = {"YcbMasterChefCan", "YcbMustardBottle", "YcbTomatoSoupCan",
                                    "ycb_bleach_cleanser", "ycb_bowl", "ycb_mug", "ycb_pitcher"};

class PoseCnnFramesTest : public ::testing::TestWithParam<int> {
 protected:
  static void SetUpTestSuite() {
    data_ = afford::testing::SharedDataDir();
    if (!fs::exists(data_ / "scenes" / "posecnn")) return;
    server_ = new ServerProcess("", {"--no-demo-models"});
    ASSERT_TRUE(server_->Start());
    ASSERT_EQ(server_->Ctl({"model", "add", (data_ / "meshes/ycb/manifest.csv").string()}).exit_code, 0);
    ASSERT_EQ(server_->Ctl({"label", "import", (data_ / "labels/affordances.json").string()}).exit_code, 0);
    for (const std::string& name : kYcb) {
      std::string state;
      for (int i = 0; i < 600 && state != "ready"; ++i) {
        state = json::parse(server_->Ctl({"--json", "model", "show", name}).out)["recognition_views"];
        if (state != "ready") std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
      ASSERT_EQ(state, "ready") << name;
    }
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  static fs::path data_;
  static ServerProcess* server_;
};
fs::path PoseCnnFramesTest::data_;
ServerProcess* PoseCnnFramesTest::server_ = nullptr;

TEST_P(PoseCnnFramesTest, TablePlaneClustersAndAnswersFromRegisteredModels) {
  if (server_ == nullptr) GTEST_SKIP() << "no " << data_ / "scenes/posecnn";
  const fs::path dir = data_ / "scenes" / "posecnn";
  char stem[16];
  std::snprintf(stem, sizeof(stem), "%06d", GetParam());
  const std::string overlay = (fs::temp_directory_path() / (std::string(stem) + "-overlay.png")).string();
  const CommandResult r = server_->Afford(
      {"--json", "recognize", (dir / (std::string(stem) + "-depth.png")).string(), "--fx", "1066.778",
       "--fy", "1067.487", "--cx", "312.9869", "--cy", "241.3109", "--depth-scale", "10000", "--rgb",
       (dir / (std::string(stem) + "-color.png")).string(), "--overlay", overlay});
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

}  // namespace
}  // namespace afford
