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
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "core/stable_poses/model_analysis.h"
#include "sim/synthetic_scene.h"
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
  static CommandResult Recognize(int index, const std::string& overlay,
                                 const std::vector<std::string>& flags = {}) {
    const fs::path dir = data_ / "scenes" / "posecnn";
    char stem[16];
    std::snprintf(stem, sizeof(stem), "%06d", index);
    std::vector<std::string> args = {
        "--json",    "recognize", (dir / (std::string(stem) + "-depth.png")).string(),
        "--fx",      "1066.778",  "--fy",
        "1067.487",  "--cx",      "312.9869",
        "--cy",      "241.3109",  "--depth-scale",
        "10000",     "--rgb",     (dir / (std::string(stem) + "-color.png")).string(),
        "--overlay", overlay,     "--min-confidence",
        "0"};
    args.insert(args.end(), flags.begin(), flags.end());
    return server_->Afford(args);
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

// The answer naming `model` whose origin projects, with the PoseCNN camera, into the pixel box
// [min_x, max_x] x [min_y, max_y] (the last such, as the answers come); null when none does.
const json* AnswerAt(const json& answer, const std::string& model, int min_x, int max_x, int min_y,
                     int max_y) {
  const json* found = nullptr;
  for (const json& o : answer["objects"]) {
    const double x = o["camera_from_object"][0][3], y = o["camera_from_object"][1][3],
                 z = o["camera_from_object"][2][3];
    const double u = 1066.778 * x / z + 312.9869, v = 1067.487 * y / z + 241.3109;
    if (o["model"] == model && u >= min_x && u <= max_x && v >= min_y && v <= max_y) found = &o;
  }
  return found;
}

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
    const json* found =
        AnswerAt(answer, object.model, object.min_x, object.max_x, object.min_y, object.max_y);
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

// In frame 2 the bleach bottle stands before the master chef can, and the soup can lies against
// it: one cluster, which no model explains, cut at the creases where they touch. Each is named
// at its place (the boxes read off the colour image), in the stable pose it rests in.
TEST_F(PoseCnnFramesTest, TouchingObjectsAreEachFound) {
  ASSERT_NE(server_, nullptr) << "no " << data_ / "scenes/posecnn"
                              << " (set AFFORD_SHARED_DATA)";
  struct Placed {
    std::string model;
    int min_x, max_x, min_y, max_y;
    std::string available;  // an affordance of the pose it rests in
  };
  const std::vector<Placed> touching = {{"ycb_bleach_cleanser", 215, 310, 30, 290, "unstable"},
                                        {"YcbMasterChefCan", 300, 410, 155, 320, "stackable-onto"},
                                        {"YcbTomatoSoupCan", 365, 500, 260, 360, "rollable"}};
  const CommandResult r =
      Recognize(2, (fs::temp_directory_path() / "touching-overlay.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json answer = json::parse(r.out);
  for (const Placed& object : touching) {
    const json* found =
        AnswerAt(answer, object.model, object.min_x, object.max_x, object.min_y, object.max_y);
    ASSERT_NE(found, nullptr) << object.model << " not found: " << r.out;
    EXPECT_EQ((*found)["affordances"][object.available]["state"], "available") << object.model;
  }
  // The same frame is cut the same way again: the same objects and unknown objects.
  const CommandResult same =
      Recognize(2, (fs::temp_directory_path() / "touching-again.png").string());
  ASSERT_EQ(same.exit_code, 0) << same.err;
  const json repeated = json::parse(same.out);
  EXPECT_EQ(repeated["objects"], answer["objects"]);
  EXPECT_EQ(repeated["unknown_objects"], answer["unknown_objects"]);
  // Not cut into parts, the cluster resembles none of them.
  const CommandResult whole = Recognize(
      2, (fs::temp_directory_path() / "touching-overlay.png").string(), {"--no-convex-parts"});
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  for (const json& o : json::parse(whole.out)["objects"])
    EXPECT_NE(o["model"], "ycb_bleach_cleanser") << whole.out;
}

// In frame 5 the bleach bottle stands in one cluster with a cracker box, a drill, a sugar box
// and a clamp, none of them registered. The bottle is cut out and named at its place (its box
// read off the colour image); what is left of the cluster comes back as an unknown object, not
// dropped.
TEST_F(PoseCnnFramesTest, ABottleCutOutOfClutterLeavesTheRestUnknown) {
  ASSERT_NE(server_, nullptr) << "no " << data_ / "scenes/posecnn"
                              << " (set AFFORD_SHARED_DATA)";
  const CommandResult r =
      Recognize(5, (fs::temp_directory_path() / "clutter-overlay.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json answer = json::parse(r.out);
  EXPECT_NE(AnswerAt(answer, "ycb_bleach_cleanser", 100, 245, 50, 315), nullptr) << r.out;
  int left_over_points = 0;
  for (const json& u : answer["unknown_objects"]) {
    if (u["reason"].get<std::string>().find("left over beside an answer") != std::string::npos)
      left_over_points += u["cluster_points"].get<int>();
  }
  EXPECT_GT(left_over_points, 20000) << r.out;
}

// The YCB mesh `file` of ../shared/data/meshes/ycb (in metres, +Z up) with its stable poses,
// and its pose whose up is +Z.
struct YcbMesh {
  TriangleMesh mesh;
  StablePoseResult poses;
  int upright = 0;
  double height_m = 0;  // upright
};
YcbMesh LoadYcbMesh(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  ModelAnalysisOptions options;
  options.import.format = file.extension().string().substr(1);
  auto analysis = AnalyzeModel(bytes, options);
  EXPECT_TRUE(analysis.ok()) << file << ": " << analysis.status();
  YcbMesh out;
  if (!analysis.ok()) return out;
  out.mesh = std::move(analysis->imported.mesh);
  out.poses = std::move(analysis->stable);
  for (size_t k = 0; k < out.poses.poses.size(); ++k)
    if (out.poses.poses[k].up.z() > out.poses.poses[out.upright].up.z())
      out.upright = static_cast<int>(k);
  for (const Eigen::Vector3d& v : out.mesh.vertices)
    out.height_m = std::max(out.height_m, (out.poses.poses[out.upright].table_from_model * v).z());
  return out;
}

class YcbStackTest : public PoseCnnFramesTest {};

// A soup can standing on the wider master chef can, in synthetic Kinect frames 0.9 m away with
// the seven YCB models registered: one cluster, whose outline steps in where the chef can ends.
// Both cans are named, each at its place. With the noise of seed 3 the taller bleach bottle
// fits the cluster whole (unlikely right) and splits it: such a cluster is tried as a stack
// too, as one no answer split.
TEST_P(YcbStackTest, ASoupCanOnAChefCanIsFoundAsBothCans) {
  ASSERT_NE(server_, nullptr) << "no " << data_ / "scenes/posecnn"
                              << " (set AFFORD_SHARED_DATA)";
  const YcbMesh chef = LoadYcbMesh(data_ / "meshes/ycb/YcbMasterChefCan.obj");
  const YcbMesh soup = LoadYcbMesh(data_ / "meshes/ycb/YcbTomatoSoupCan.obj");
  std::vector<SceneModel> models = {{&chef.mesh, &chef.poses}, {&soup.mesh, &soup.poses}};
  PlacedObject bottom{0, chef.upright, 0, 0, 1.0, 0, 0};
  PlacedObject top{1, soup.upright, 0.002, -0.003, 2.5, 0, chef.height_m};
  SceneOptions options;
  options.seed = GetParam();
  options.look_at = Eigen::Vector3d(0, 0, chef.height_m);
  options.camera_distance_m = 0.9;
  options.camera_elevation_rad = 0.53;  // 30 degrees
  auto scene = RenderScene(models, {bottom, top}, options);
  ASSERT_TRUE(scene.ok()) << scene.status();
  const std::string frame =
      (fs::temp_directory_path() / ("ycb_stack_" + std::to_string(GetParam()) + ".png")).string();
  std::ofstream(frame, std::ios::binary) << *EncodeDepthPng(scene->depth_mm, 640, 480);
  const CommandResult r =
      server_->Afford({"--json", "recognize", frame, "--fx", "525", "--fy", "525", "--cx", "319.5",
                       "--cy", "239.5", "--depth-scale", "1000", "--min-confidence", "0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json answer = json::parse(r.out);
  EXPECT_EQ(answer["clusters"], 1);
  const std::vector<std::pair<std::string, const YcbMesh*>> cans = {{"YcbMasterChefCan", &chef},
                                                                    {"YcbTomatoSoupCan", &soup}};
  for (size_t k = 0; k < cans.size(); ++k) {
    const BoundingBox box = ComputeBoundingBox(cans[k].second->mesh.vertices);
    const Eigen::Vector3d centre = (box.min + box.max) / 2;
    bool found = false;
    for (const json& o : answer["objects"]) {
      if (o["model"] != cans[k].first) continue;
      Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j)
          camera_from_object.matrix()(i, j) = o["camera_from_object"][i][j];
      found |= (camera_from_object * centre - scene->camera_from_object[k] * centre).norm() < 0.02;
    }
    EXPECT_TRUE(found) << cans[k].first << " not named at its place: " << answer.dump(1);
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, YcbStackTest, ::testing::Values(1, 2, 3));

}  // namespace
}  // namespace afford
