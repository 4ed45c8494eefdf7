// Recognition through the real affordd and the real afford CLI: models registered with
// affordctl, their views made in the background, synthetic Kinect-like frames with exact
// ground truth sent as 16-bit PNGs, answers checked against that truth; bad frames and options
// through the C++ client library.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "affordance/v1/affordance.grpc.pb.h"
#include "core/geometry/part_labels.h"
#include "core/geometry/primitives.h"
#include "core/parts/part_label_import.h"
#include "sim/synthetic_scene.h"
#include "tests/testing/answer_json.h"
#include "tests/testing/demo_models_in_server.h"
#include "tests/testing/server_process.h"
#include "tests/testing/suite_set_up.h"
#include "tests/testing/time_scale.h"

namespace afford {
namespace {

using ::afford::testing::CameraFromObject;
using ::afford::testing::CommandResult;
using ::afford::testing::KnownModel;
using ::afford::testing::RegisterDemoModels;
using ::afford::testing::Scaled;
using ::afford::testing::ServerProcess;
using ::afford::testing::WaitForViewsState;
using nlohmann::json;
using ::testing::HasSubstr;
namespace fs = std::filesystem;
namespace pb = ::affordance::v1;

const std::string kDemoLabels = std::string(AFFORD_SOURCE_DIR) + "/deploy/demo_labels.json";
const std::vector<std::string> kModels = {"box", "mug", "bottle", "can", "bowl", "ball"};
const std::vector<std::string> kIntrinsics = {"--fx",  "525",  "--fy",  "525",           "--cx",
                                              "319.5", "--cy", "239.5", "--depth-scale", "1000"};

class RecognitionCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_set_up_.Run([] {
      dir_ = afford::testing::MakeTempDir("afford_recognition_");
      server_ = new ServerProcess("", {"--no-demo-models"});
      ASSERT_TRUE(server_->Start());
      // With their part labels, for the label image of a recognised frame.
      std::string error;
      ASSERT_TRUE(RegisterDemoModels(*server_, dir_, kModels, {}, &models_, &error)) << error;
      ASSERT_EQ(server_->Ctl({"label", "import", kDemoLabels}).exit_code, 0);
      // Views are made in the background after registration: wait for them (bounded).
      for (const std::string& name : kModels)
        ASSERT_EQ(WaitForViewsState(*server_, name, "ready", std::chrono::seconds(120)), "ready")
            << name;
      // The list says the same per model.
      const json listed = json::parse(server_->Ctl({"--json", "model", "list"}).out);
      ASSERT_EQ(listed["models"].size(), kModels.size());
      for (const json& m : listed["models"])
        EXPECT_EQ(m["recognition_views"], "ready") << m["name"];
    });
  }
  void SetUp() override { ASSERT_TRUE(suite_set_up_.ok()) << suite_set_up_.failures(); }
  inline static afford::testing::SuiteSetUp suite_set_up_;
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    fs::remove_all(dir_);
  }

  static int ModelIndex(const std::string& name) {
    for (size_t i = 0; i < models_.size(); ++i) {
      if (models_[i].name == name) return static_cast<int>(i);
    }
    return -1;
  }

  // The most probable pose whose up (model frame) is within 20 degrees of `up`.
  static int PoseWithUp(const std::string& name, const Eigen::Vector3d& up) {
    const auto& poses = models_[ModelIndex(name)].poses.poses;
    for (size_t i = 0; i < poses.size(); ++i) {
      if (poses[i].up.normalized().dot(up.normalized()) > std::cos(20 * M_PI / 180)) {
        return static_cast<int>(i);
      }
    }
    return -1;
  }

  static SyntheticScene WriteScene(const std::vector<PlacedObject>& placed, const std::string& path,
                                   uint64_t seed) {
    std::vector<SceneModel> scene_models;
    for (const KnownModel& m : models_) scene_models.push_back({&m.mesh, &m.poses});
    SceneOptions options;
    options.seed = seed;
    auto scene = RenderScene(scene_models, placed, options);
    EXPECT_TRUE(scene.ok()) << scene.status();
    auto png = EncodeDepthPng(scene->depth_mm, 640, 480);
    EXPECT_TRUE(png.ok());
    std::ofstream(path, std::ios::binary) << *png;
    return *scene;
  }

  // The can upright on the box (placed 0 the box, 1 the can), one cluster.
  static SyntheticScene WriteCanOnBox(const std::string& path, std::vector<PlacedObject>* placed) {
    const int can = ModelIndex("can"), box = ModelIndex("box");
    const int can_upright = PoseWithUp("can", {0, 0, 1});
    EXPECT_GE(can_upright, 0);
    double height = 0;
    for (const Eigen::Vector3d& v : models_[box].mesh.vertices)
      height = std::max(height, (models_[box].poses.poses[0].table_from_model * v).z());
    *placed = {{box, 0, 0.0, 0.0, 0.3, 0}};
    PlacedObject top{can, can_upright, 0.01, -0.005, 1.1, 0};
    top.z_m = height;
    placed->push_back(top);
    return WriteScene(*placed, path, 11);
  }

  static json RecognizeJson(const std::string& frame, const std::vector<std::string>& extra) {
    std::vector<std::string> args = {"--json", "recognize", frame};
    args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
    args.insert(args.end(), extra.begin(), extra.end());
    const CommandResult r = server_->Afford(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? json::parse(r.out) : json();
  }

  static std::string dir_;
  static ServerProcess* server_;
  static std::vector<KnownModel> models_;
};
std::string RecognitionCliTest::dir_;
ServerProcess* RecognitionCliTest::server_ = nullptr;
std::vector<KnownModel> RecognitionCliTest::models_;

TEST_F(RecognitionCliTest, FindsModelsPosesStablePosesAndAffordances) {
  const int mug = ModelIndex("mug"), bottle = ModelIndex("bottle"), box = ModelIndex("box");
  const int mug_upright = PoseWithUp("mug", {0, 0, 1});
  const int mug_upside_down = PoseWithUp("mug", {0, 0, -1});
  const int bottle_lying = PoseWithUp("bottle", {1, 0, 0}) >= 0 ? PoseWithUp("bottle", {1, 0, 0})
                                                                : PoseWithUp("bottle", {0, 1, 0});
  const int bottle_upright = PoseWithUp("bottle", {0, 0, 1});
  ASSERT_GE(mug_upright, 0);
  ASSERT_GE(mug_upside_down, 0);
  ASSERT_GE(bottle_lying, 0);
  ASSERT_GE(bottle_upright, 0);
  const std::vector<PlacedObject> placed = {{box, 0, -0.22, 0.05, 0.4, 0},
                                            {mug, mug_upright, 0.0, 0.12, 1.0, 0},
                                            {bottle, bottle_lying, 0.2, -0.05, -0.3, 0}};
  const std::string frame = dir_ + "/scene.png", overlay = dir_ + "/overlay.png";
  const std::string labels = dir_ + "/labels.png";
  const SyntheticScene scene = WriteScene(placed, frame, 7);

  std::vector<std::string> args = {"--json", "recognize", frame, "--overlay",
                                   overlay,  "--labels",  labels};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult r = server_->Afford(args);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const json answer = json::parse(r.out);
  ASSERT_EQ(answer["objects"].size(), 3u) << answer.dump(1);
  EXPECT_EQ(answer["clusters"], 3);
  EXPECT_TRUE(answer["models_without_views"].empty());
  // The table normal points at the camera, which looks down on it from 0.9 m.
  EXPECT_GT(answer["support_plane"]["offset_m"].get<double>(), 0.6);

  for (const json& object : answer["objects"]) {
    const Eigen::Isometry3d camera_from_object = CameraFromObject(object);
    // Which placed object: the one whose true origin is nearest.
    int truth = -1;
    double nearest = 1e9;
    for (size_t i = 0; i < placed.size(); ++i) {
      const double d =
          (scene.camera_from_object[i].translation() - camera_from_object.translation()).norm();
      if (d < nearest) {
        nearest = d;
        truth = static_cast<int>(i);
      }
    }
    const KnownModel& model = models_[placed[truth].model];
    EXPECT_EQ(object["model"], model.name);
    EXPECT_LT(nearest, 0.02) << model.name;
    ASSERT_FALSE(object["stable_pose"].is_null()) << model.name;
    // The found pose is the true one, or one that symmetry makes the same (a box's top and
    // bottom face): same support area and centre-of-mass height.
    const StablePose& found = model.poses.poses[object["stable_pose"].get<int>()];
    const StablePose& true_pose = model.poses.poses[*placed[truth].stable_pose];
    EXPECT_NEAR(found.support_area_m2, true_pose.support_area_m2, 1e-6) << model.name;
    EXPECT_NEAR(found.com_height_m, true_pose.com_height_m, 1e-6) << model.name;

    const json& a = object["affordances"];
    ASSERT_EQ(a.size(), 6u);
    if (model.name == "mug") {
      EXPECT_EQ(a["containment"]["state"], "available");
      EXPECT_EQ(a["containment"]["source"], "label");
      EXPECT_EQ(a["liquid-containment"]["state"], "available");
      EXPECT_EQ(a["rollable"]["state"], "absent");
      // Stackable onto only upside down: hidden, and turning it over is the way there.
      EXPECT_EQ(a["stackable-onto"]["state"], "hidden");
      EXPECT_EQ(a["stackable-onto"]["target_stable_pose"], mug_upside_down);
      EXPECT_NEAR(a["stackable-onto"]["reorientation_deg"].get<double>(), 180, 15);
    } else if (model.name == "bottle") {
      EXPECT_EQ(a["rollable"]["state"], "available");
      EXPECT_EQ(a["containment"]["state"], "hidden");
      EXPECT_EQ(a["containment"]["target_stable_pose"], bottle_upright);
      EXPECT_NEAR(a["containment"]["reorientation_deg"].get<double>(), 90, 15);
    } else {
      EXPECT_EQ(a["stackable-onto"]["state"], "available");
      EXPECT_EQ(a["containment"]["state"], "absent");
    }
  }
  const cv::Mat picture = cv::imread(overlay, cv::IMREAD_COLOR);
  ASSERT_FALSE(picture.empty());
  EXPECT_EQ(picture.cols, 640);
  EXPECT_EQ(picture.rows, 480);

  // The part-label image from the poses found: the mug's pixels carry the mug's parts, the
  // (unlabelled) box's None, the table Background.
  const cv::Mat label_image = cv::imread(labels, cv::IMREAD_COLOR);
  ASSERT_EQ(label_image.cols, 640);
  auto colour_at = [&](size_t pixel) {
    const cv::Vec3b bgr =
        label_image.at<cv::Vec3b>(static_cast<int>(pixel / 640), static_cast<int>(pixel % 640));
    return std::array<int, 3>{bgr[2], bgr[1], bgr[0]};
  };
  const std::array<int, 3> kContain = {255, 255, 0}, kGrasp = {0, 255, 0}, kWrap = {0, 0, 255},
                           kNone = {255, 255, 255}, kBackground = {0, 0, 0};
  int mug_pixels = 0, mug_parts = 0, box_pixels = 0, box_none = 0, table = 0, table_background = 0;
  for (size_t p = 0; p < scene.object_index.size(); ++p) {
    const std::array<int, 3> c = colour_at(p);
    if (scene.object_index[p] == 1) {
      ++mug_pixels;
      mug_parts += c == kContain || c == kGrasp || c == kWrap;
    } else if (scene.object_index[p] == 0) {
      ++box_pixels;
      box_none += c == kNone;
    } else if (std::isfinite(scene.depth.depth_m[p])) {
      ++table;
      table_background += c == kBackground;
    }
  }
  ASSERT_GT(mug_pixels, 1000);
  EXPECT_GT(mug_parts, 0.9 * mug_pixels);
  EXPECT_GT(box_none, 0.9 * box_pixels);
  EXPECT_GT(table_background, 0.97 * table);
}

TEST_F(RecognitionCliTest, ACanStackedOnABoxIsFoundOnIt) {
  // One cluster holds both. Whichever is found first, the other is split off and found resting
  // on the box's top or under the can, not beside them on the table.
  const std::string frame = dir_ + "/stacked.png";
  std::vector<PlacedObject> placed;
  const SyntheticScene scene = WriteCanOnBox(frame, &placed);

  std::vector<std::string> args = {"--json", "recognize", frame};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult r = server_->Afford(args);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const json answer = json::parse(r.out);
  EXPECT_EQ(answer["clusters"], 1);
  ASSERT_EQ(answer["objects"].size(), 2u) << answer.dump(1);
  std::vector<std::string> names;
  for (const json& object : answer["objects"]) {
    names.push_back(object["model"]);
    const int truth = object["model"] == "box" ? 0 : 1;
    const KnownModel& model = models_[placed[truth].model];
    // Where its centre is: a can upside down is the can upright, its origin elsewhere.
    const BoundingBox bounds = ComputeBoundingBox(model.mesh.vertices);
    const Eigen::Vector3d centre = (bounds.min + bounds.max) / 2;
    EXPECT_LT((CameraFromObject(object) * centre - scene.camera_from_object[truth] * centre).norm(),
              0.02)
        << model.name;
    // In the pose it was placed in (the box's, up to its symmetry: the same support area).
    ASSERT_FALSE(object["stable_pose"].is_null()) << model.name;
    EXPECT_NEAR(model.poses.poses[object["stable_pose"].get<int>()].support_area_m2,
                model.poses.poses[*placed[truth].stable_pose].support_area_m2, 1e-6)
        << model.name;
  }
  EXPECT_THAT(names, ::testing::UnorderedElementsAre("box", "can"));
}

TEST_F(RecognitionCliTest, AnAnswerLessSureThanAskedOnANamedClusterComesBackUnknown) {
  // The can on the box: both named at min_confidence 0; asked for more than the less sure is,
  // it comes back unknown beside the other, as its own part of the cluster.
  const std::string frame = dir_ + "/stacked_unsure.png";
  std::vector<PlacedObject> placed;
  WriteCanOnBox(frame, &placed);
  const json everything = RecognizeJson(frame, {"--min-confidence", "0"});
  ASSERT_EQ(everything["objects"].size(), 2u) << everything.dump(1);
  std::map<std::string, double> confidence;
  std::map<std::string, int> points;
  for (const json& o : everything["objects"]) {
    confidence[o["model"]] = o["confidence"];
    points[o["model"]] = o["cluster_points"];
  }
  ASSERT_EQ(confidence.size(), 2u);
  const auto [surer, less_sure] = confidence["box"] >= confidence["can"]
                                      ? std::make_pair("box", "can")
                                      : std::make_pair("can", "box");
  ASSERT_GT(confidence[surer], confidence[less_sure]);
  char threshold[32];
  std::snprintf(threshold, sizeof(threshold), "%.17g",
                (confidence[surer] + confidence[less_sure]) / 2);
  const json split = RecognizeJson(frame, {"--min-confidence", threshold});
  ASSERT_EQ(split["objects"].size(), 1u) << split.dump(1);
  EXPECT_EQ(split["objects"][0]["model"], surer);
  ASSERT_EQ(split["unknown_objects"].size(), 1u) << split.dump(1);
  const json& unknown = split["unknown_objects"][0];
  EXPECT_EQ(unknown["resembled_model"], less_sure);
  EXPECT_EQ(unknown["cluster_points"], points[less_sure]) << "its own part, not the cluster";
  EXPECT_THAT(unknown["reason"].get<std::string>(), HasSubstr("not sure enough: confidence"));
}

TEST_F(RecognitionCliTest, WhatAnAnswerLeavesUnexplainedIsAnUnknownObjectBesideIt) {
  // Only the box asked for: the can on it is what the box leaves unexplained of the cluster.
  const std::string frame = dir_ + "/stacked_box_only.png";
  std::vector<PlacedObject> placed;
  const SyntheticScene scene = WriteCanOnBox(frame, &placed);
  const json answer = RecognizeJson(frame, {"--models", "box"});
  ASSERT_EQ(answer["objects"].size(), 1u) << answer.dump(1);
  EXPECT_EQ(answer["objects"][0]["model"], "box");
  ASSERT_EQ(answer["unknown_objects"].size(), 1u) << answer.dump(1);
  const json& can = answer["unknown_objects"][0];
  EXPECT_THAT(can["reason"].get<std::string>(), HasSubstr("left over beside an answer"));
  // It stands where the can stands, as high as the can's top.
  const BoundingBox bounds = ComputeBoundingBox(models_[placed[1].model].mesh.vertices);
  const Eigen::Vector3d centre = scene.camera_from_object[1] * ((bounds.min + bounds.max) / 2);
  const json& at = can["box"]["centre"];
  EXPECT_LT((Eigen::Vector3d(at[0], at[1], at[2]) - centre).norm(), 0.05) << can.dump(1);
  EXPECT_GT(can["cluster_points"].get<int>(), 100);
}

TEST_F(RecognitionCliTest, ACanOnTheSameCanIsFoundAsTwoWhenStacksWithoutAStepAreAskedFor) {
  // Two of the same can show no step in their outline: asked for, the cluster is cut where the
  // can ends and both cans are named, each at its place.
  const int can = ModelIndex("can");
  const int can_upright = PoseWithUp("can", {0, 0, 1});
  ASSERT_GE(can_upright, 0);
  double height = 0;
  for (const Eigen::Vector3d& v : models_[can].mesh.vertices)
    height = std::max(height, (models_[can].poses.poses[can_upright].table_from_model * v).z());
  std::vector<PlacedObject> placed = {{can, can_upright, 0.0, 0.0, 0.3, 0}};
  PlacedObject top{can, can_upright, 0.0, 0.0, 0.3, 0};
  top.z_m = height;
  placed.push_back(top);
  const std::string frame = dir_ + "/cans.png";
  const SyntheticScene scene = WriteScene(placed, frame, 12);
  auto cans_named = [&](bool stacks_without_step) {
    std::vector<std::string> args = {"--json", "recognize", frame};
    args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
    if (stacks_without_step) args.push_back("--stacks-without-step");
    const CommandResult r = server_->Afford(args);
    EXPECT_EQ(r.exit_code, 0) << r.err << r.out;
    const json answer = json::parse(r.out);
    EXPECT_EQ(answer["clusters"], 1);
    std::vector<int> which_can;  // of each can named: the placed can it is at (0 lower)
    for (const json& object : answer["objects"]) {
      if (object["model"] != "can") continue;
      const BoundingBox bounds = ComputeBoundingBox(models_[can].mesh.vertices);
      const Eigen::Vector3d centre = (bounds.min + bounds.max) / 2;
      const Eigen::Vector3d at = CameraFromObject(object) * centre;
      double nearest = INFINITY;
      int which = -1;
      for (int k = 0; k < 2; ++k) {
        const double d = (at - scene.camera_from_object[k] * centre).norm();
        if (d < nearest) nearest = d, which = k;
      }
      EXPECT_LT(nearest, 0.02);
      which_can.push_back(which);
    }
    std::sort(which_can.begin(), which_can.end());
    return which_can;
  };
  EXPECT_LT(cans_named(false).size(), 2u);
  EXPECT_EQ(cans_named(true), (std::vector<int>{0, 1})) << "the lower can and the upper";
}

TEST_F(RecognitionCliTest, StreamsAFolderOfFramesInOrder) {
  const std::string frames = dir_ + "/stream";
  fs::create_directories(frames);
  const int can = ModelIndex("can"), bowl = ModelIndex("bowl");
  WriteScene({{can, 0, -0.1, 0, 0.2, 0}}, frames + "/000-depth.png", 1);
  WriteScene({{bowl, PoseWithUp("bowl", {0, 0, 1}), 0.1, 0.05, 0, 0}}, frames + "/001-depth.png",
             2);
  std::vector<std::string> args = {"--json", "stream", frames};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult r = server_->Afford(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream lines(r.out);
  std::vector<json> answers;
  for (std::string line; std::getline(lines, line);) answers.push_back(json::parse(line));
  ASSERT_EQ(answers.size(), 2u);
  EXPECT_EQ(answers[0]["frame_id"], 0);
  EXPECT_EQ(answers[1]["frame_id"], 1);
  ASSERT_EQ(answers[0]["objects"].size(), 1u);
  ASSERT_EQ(answers[1]["objects"].size(), 1u);
  EXPECT_EQ(answers[0]["objects"][0]["model"], "can");
  EXPECT_EQ(answers[1]["objects"][0]["model"], "bowl");
  EXPECT_EQ(answers[1]["objects"][0]["affordances"]["liquid-containment"]["state"], "available");
  EXPECT_THAT(r.err, HasSubstr("2 frames, median round trip"));
}

TEST_F(RecognitionCliTest, OptionsRestrictAndLimit) {
  const int box = ModelIndex("box"), ball = ModelIndex("ball");
  const std::string frame = dir_ + "/two.png";
  WriteScene({{box, 0, -0.15, 0, 0.3, 0}, {ball, 0, 0.15, 0, 0, 0}}, frame, 3);
  std::vector<std::string> args = {"--json", "recognize", frame, "--models", "ball,mug"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const json only_ball = json::parse(server_->Afford(args).out);
  ASSERT_EQ(only_ball["objects"].size(), 1u) << only_ball.dump(1);
  EXPECT_EQ(only_ball["objects"][0]["model"], "ball");
  EXPECT_EQ(only_ball["clusters"], 2);
  args = {"--json", "recognize", frame, "--max-objects", "1", "--descriptor", "vfh", "--k", "10"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const json one = json::parse(server_->Afford(args).out);
  EXPECT_EQ(one["objects"].size(), 1u);
}

// The box is not among the models asked for: it comes back as an unknown object, with its box
// on the table, its height and pixels, drawn grey in the overlay; the ball is named as before.
// A ball a tenth larger than the registered one has its shape but not its size: the model
// fits it best shrunk, and the answer comes back as an unknown object saying so. The ball
// itself is named.
TEST_F(RecognitionCliTest, ABallOfAnotherSizeIsNotTheRegisteredBall) {
  const KnownModel& ball = models_[ModelIndex("ball")];
  // The larger ball in the table's frame, resting where the registered one rests.
  const Eigen::Isometry3d on_table = ball.poses.poses[0].table_from_model;
  TriangleMesh larger = ball.mesh;
  for (Eigen::Vector3d& v : larger.vertices) v = 1.1 * (on_table * v);
  StablePoseResult rests = ball.poses;
  rests.poses.resize(1);
  rests.poses[0].table_from_model = Eigen::Isometry3d::Identity();
  SceneOptions options;
  options.seed = 5;
  const auto scene = RenderScene({{&larger, &rests}}, {{0, 0, 0.0, 0.0, 0.0, 0}}, options);
  ASSERT_TRUE(scene.ok()) << scene.status();
  const std::string frame = dir_ + "/larger_ball.png";
  std::ofstream(frame, std::ios::binary) << *EncodeDepthPng(scene->depth_mm, 640, 480);
  const json answer = RecognizeJson(frame, {"--models", "ball"});
  EXPECT_TRUE(answer["objects"].empty()) << answer.dump(1);
  ASSERT_EQ(answer["unknown_objects"].size(), 1u) << answer.dump(1);
  const std::string reason = answer["unknown_objects"][0]["reason"];
  EXPECT_THAT(reason, HasSubstr("ball fitted best"));
  const std::string says = "but is not the object's size: the model fits it best scaled by ";
  ASSERT_THAT(reason, HasSubstr(says));
  EXPECT_THAT(reason, HasSubstr("(more than 6% from its own)"));
  // The object is 1.1 times the model; the fit to its visible cap comes within 3%.
  const double scale = std::stod(reason.substr(reason.find(says) + says.size()));
  EXPECT_NEAR(scale, 1.1, 0.03) << reason;
  // The size is checked before the confidence: asked for near certainty, the reason given is
  // still the size, which says what is wrong.
  const json strict = RecognizeJson(frame, {"--models", "ball", "--min-confidence", "0.9999"});
  ASSERT_EQ(strict["unknown_objects"].size(), 1u) << strict.dump(1);
  EXPECT_THAT(strict["unknown_objects"][0]["reason"].get<std::string>(), HasSubstr(says));

  const std::string same = dir_ + "/same_ball.png";
  WriteScene({{ModelIndex("ball"), 0, 0.0, 0.0, 0.0, 0}}, same, 5);
  const json named = RecognizeJson(same, {"--models", "ball"});
  ASSERT_EQ(named["objects"].size(), 1u) << named.dump(1);
  EXPECT_EQ(named["objects"][0]["model"], "ball");
  EXPECT_NEAR(named["objects"][0]["fitted_scale"].get<double>(), 1.0, 0.03) << named.dump(1);
}

TEST_F(RecognitionCliTest, AnUnregisteredObjectIsAnsweredAsUnknown) {
  const int box = ModelIndex("box"), ball = ModelIndex("ball");
  const std::string frame = dir_ + "/known_and_unknown.png";
  const SyntheticScene scene =
      WriteScene({{box, 0, -0.15, 0, 0.3, 0}, {ball, 0, 0.15, 0, 0, 0}}, frame, 3);
  const std::string overlay = dir_ + "/known_and_unknown_overlay.png";
  std::vector<std::string> args = {"--json",   "recognize", frame,  "--models",
                                   "ball,mug", "--overlay", overlay};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult r = server_->Afford(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json answer = json::parse(r.out);
  ASSERT_EQ(answer["objects"].size(), 1u) << answer.dump(1);
  EXPECT_EQ(answer["objects"][0]["model"], "ball");
  ASSERT_EQ(answer["unknown_objects"].size(), 1u) << answer.dump(1);
  const json& unknown = answer["unknown_objects"][0];
  // The demo box is 0.20 x 0.15 x 0.10 m, lying on its largest face; its hidden sides are
  // not in the points, so the box of what is seen is at most the box itself.
  const json& extents = unknown["box"]["extents_m"];
  EXPECT_NEAR(extents[0].get<double>(), 0.20, 0.02);
  EXPECT_NEAR(extents[1].get<double>(), 0.15, 0.02);
  EXPECT_NEAR(extents[2].get<double>(), 0.10, 0.015);
  EXPECT_NEAR(unknown["height_m"].get<double>(), 0.10, 0.01);
  // Its centre: the box's centre (the model's origin is under it on the table), 5 cm up.
  const Eigen::Vector3d truth = scene.camera_from_object[0] * Eigen::Vector3d(0, 0, 0.05);
  const json& centre = unknown["box"]["centre"];
  EXPECT_LT((Eigen::Vector3d(centre[0], centre[1], centre[2]) - truth).norm(), 0.03)
      << centre.dump();
  // One axis along the table's normal.
  const json& up = unknown["box"]["axes"][2];
  const json& normal = unknown["support_plane"]["normal"];
  EXPECT_GT(std::abs(Eigen::Vector3d(up[0], up[1], up[2])
                         .dot(Eigen::Vector3d(normal[0], normal[1], normal[2]))),
            0.999);
  const json& pixels = unknown["pixel_box"];
  EXPECT_LT(pixels["x_max"].get<int>(), 320) << "the box stands left of the ball";
  EXPECT_GT(unknown["cluster_points"].get<int>(), 2000);
  EXPECT_FALSE(unknown["reason"].get<std::string>().empty());
  // What its shape affords as it stands, estimated: every affordance, source "estimated", the
  // confidence that of the state given; a box lying flat does not roll and carries a load.
  const json& estimated = unknown["affordances"];
  ASSERT_EQ(estimated.size(), 6u) << estimated.dump();
  for (const auto& [name, value] : estimated.items()) {
    EXPECT_EQ(value["source"], "estimated") << name;
    EXPECT_GE(value["confidence"].get<double>(), 0.5) << name;
    EXPECT_LE(value["confidence"].get<double>(), 1.0) << name;
    EXPECT_TRUE(value["state"] == "available" || value["state"] == "absent") << name;
  }
  EXPECT_EQ(estimated["rollable"]["state"], "absent") << estimated.dump(1);
  EXPECT_EQ(estimated["stackable-onto"]["state"], "available") << estimated.dump(1);
  // Drawn grey: the middle of its pixels has no colour.
  const cv::Mat picture = cv::imread(overlay, cv::IMREAD_COLOR);
  ASSERT_FALSE(picture.empty());
  const cv::Vec3b middle =
      picture.at<cv::Vec3b>((pixels["y_min"].get<int>() + pixels["y_max"].get<int>()) / 2,
                            (pixels["x_min"].get<int>() + pixels["x_max"].get<int>()) / 2);
  EXPECT_EQ(middle[0], middle[1]);
  EXPECT_EQ(middle[1], middle[2]);
  // --explain says what came of each cluster: the ball named, the box refused with its reason.
  args = {"recognize", frame, "--models", "ball,mug", "--explain"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult explained = server_->Afford(args);
  ASSERT_EQ(explained.exit_code, 0) << explained.err;
  EXPECT_THAT(explained.out, HasSubstr("what came of the 2 cluster(s):"));
  EXPECT_THAT(explained.out, HasSubstr("named ball: confidence "));
  EXPECT_THAT(explained.out,
              HasSubstr("refused, " + std::to_string(unknown["cluster_points"].get<int>()) +
                        " points: " + unknown["reason"].get<std::string>()));
  // Under each cluster, the other model tried on it (of the two asked for), with its score and
  // why it was not the answer; the JSON carries the same.
  size_t other_fits = 0;
  auto check_fits = [&](const json& fits, const std::string& answer_model) {
    double previous = 2;
    for (const json& fit : fits) {
      ++other_fits;
      const std::string model = fit["model"];
      EXPECT_TRUE(model == "ball" || model == "mug") << fit.dump();
      EXPECT_NE(model, answer_model) << fit.dump();
      EXPECT_LE(fit["score"].get<double>(), previous) << fits.dump(1);
      previous = fit["score"].get<double>();
      const std::string reason = fit["reason"];
      EXPECT_FALSE(reason.empty());
      EXPECT_THAT(explained.out, HasSubstr("also tried " + model + ": score ")) << explained.out;
      EXPECT_THAT(explained.out, HasSubstr(reason)) << explained.out;
    }
  };
  check_fits(answer["objects"][0]["other_fits"], "ball");
  check_fits(unknown["other_fits"], unknown["resembled_model"]);
  EXPECT_GE(other_fits, 1u) << answer.dump(1);
  // A frame of only unknown objects names none.
  args = {"--json", "recognize", frame, "--models", "mug"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const json none = json::parse(server_->Afford(args).out);
  EXPECT_EQ(none["objects"].size(), 0u) << none.dump(1);
  EXPECT_EQ(none["unknown_objects"].size(), 2u) << none.dump(1);
}

// Each answer carries a confidence in [0, 1]; min_confidence moves the answers below it to
// unknown_objects, with the model they resembled, its confidence and the reason.
TEST_F(RecognitionCliTest, MinConfidenceMovesUnsureAnswersToUnknownObjects) {
  const int ball = ModelIndex("ball"), can = ModelIndex("can");
  const std::string frame = dir_ + "/ball_and_can.png";
  WriteScene({{ball, 0, -0.15, 0, 0, 0}, {can, 0, 0.15, 0, 0, 0}}, frame, 4);
  auto recognize = [&](const std::vector<std::string>& extra) {
    std::vector<std::string> args = {"--json", "recognize", frame};
    args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
    args.insert(args.end(), extra.begin(), extra.end());
    const CommandResult r = server_->Afford(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out);
  };
  const json everything = recognize({"--min-confidence", "0"});
  ASSERT_EQ(everything["objects"].size(), 2u) << everything.dump(1);
  EXPECT_EQ(everything["unknown_objects"].size(), 0u);
  std::map<std::string, double> confidence;
  for (const json& o : everything["objects"]) {
    const double c = o["confidence"];
    EXPECT_GT(c, 0.0);
    EXPECT_LT(c, 1.0);
    confidence[o["model"]] = c;
    EXPECT_GE(o["evidence"]["score_margin"].get<double>(), -1.0);
    EXPECT_GE(o["evidence"]["extents_mismatch"].get<double>(), 0.0);
  }
  ASSERT_EQ(confidence.count("ball") + confidence.count("can"), 2u);
  // The default (0.5) names what is more likely right than wrong, and the order is kept.
  const json by_default = recognize({});
  size_t named = 0;
  for (const auto& [model, c] : confidence) named += c >= 0.5;
  EXPECT_EQ(by_default["objects"].size(), named);
  // Between the two confidences: the less sure answer moves, the surer one stays.
  const auto [surer, less_sure] = confidence["ball"] >= confidence["can"]
                                      ? std::make_pair("ball", "can")
                                      : std::make_pair("can", "ball");
  const double between = (confidence[surer] + confidence[less_sure]) / 2;
  ASSERT_GT(confidence[surer], confidence[less_sure]);
  char threshold[32];
  std::snprintf(threshold, sizeof(threshold), "%.17g", between);
  const json split = recognize({"--min-confidence", threshold});
  ASSERT_EQ(split["objects"].size(), 1u) << split.dump(1);
  EXPECT_EQ(split["objects"][0]["model"], surer);
  ASSERT_EQ(split["unknown_objects"].size(), 1u);
  EXPECT_EQ(split["unknown_objects"][0]["resembled_model"], less_sure);
  EXPECT_DOUBLE_EQ(split["unknown_objects"][0]["resembled_confidence"].get<double>(),
                   confidence[less_sure]);
  // 1: nothing is that sure; both come back unknown, each saying why.
  const json none = recognize({"--min-confidence", "1"});
  EXPECT_EQ(none["objects"].size(), 0u);
  ASSERT_EQ(none["unknown_objects"].size(), 2u) << none.dump(1);
  for (const json& u : none["unknown_objects"]) {
    const std::string model = u["resembled_model"];
    ASSERT_EQ(confidence.count(model), 1u) << model;
    EXPECT_DOUBLE_EQ(u["resembled_confidence"].get<double>(), confidence[model]);
    EXPECT_THAT(u["reason"].get<std::string>(), HasSubstr("not sure enough: confidence"));
    EXPECT_THAT(u["reason"].get<std::string>(), HasSubstr("< min_confidence 1"));
  }
  // The CLI refuses a confidence that is not a number, and a depth scale of 0, before sending.
  std::vector<std::string> args = {"recognize", frame, "--min-confidence", "sure"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  EXPECT_EQ(server_->Afford(args).exit_code, 2);
  args = {"recognize", frame};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  args.insert(args.end(), {"--depth-scale", "0"});  // after the intrinsics' own scale
  const CommandResult zero_scale = server_->Afford(args);
  EXPECT_EQ(zero_scale.exit_code, 2);
  EXPECT_THAT(zero_scale.err, HasSubstr("--depth-scale must be a positive number"));
}

// A model whose views cannot be made (a 5 mm speck shows too few points from every viewpoint)
// is not matched, and the answer names it, asked for or not.
TEST_F(RecognitionCliTest, AModelWithoutViewsIsNamedInTheAnswer) {
  const std::string speck = dir_ + "/speck.obj";
  std::ofstream(speck) << "v 0 0 0\nv 0.005 0 0\nv 0 0.005 0\nv 0.005 0.005 0\n"
                          "v 0 0 0.005\nv 0.005 0 0.005\nv 0 0.005 0.005\nv 0.005 0.005 0.005\n"
                          "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  ASSERT_EQ(server_->Ctl({"model", "add", speck}).exit_code, 0);
  const std::string state =
      WaitForViewsState(*server_, "speck", "failed", std::chrono::seconds(30));
  ASSERT_THAT(state, HasSubstr("failed: no view of the mesh had enough points"));
  const int ball = ModelIndex("ball");
  const std::string frame = dir_ + "/ball.png";
  WriteScene({{ball, 0, 0, 0, 0, 0}}, frame, 5);
  for (const std::vector<std::string>& restrict :
       {std::vector<std::string>{}, std::vector<std::string>{"--models", "ball,speck"}}) {
    std::vector<std::string> args = {"--json", "recognize", frame};
    args.insert(args.end(), restrict.begin(), restrict.end());
    args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
    const json answer = json::parse(server_->Afford(args).out);
    EXPECT_EQ(answer["models_without_views"], json::array({"speck"})) << answer.dump(1);
    ASSERT_EQ(answer["objects"].size(), 1u) << answer.dump(1);
    EXPECT_EQ(answer["objects"][0]["model"], "ball");
  }
}

// The signature and a valid IHDR chunk (8-bit RGB) claiming width x height, then IEND.
std::string PngHeaderOnly(uint32_t width, uint32_t height) {
  auto put32 = [](std::string& out, uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8)
      out.push_back(static_cast<char>((v >> shift) & 0xff));
  };
  auto crc32 = [](const std::string& bytes) {
    uint32_t crc = 0xffffffffu;
    for (const char c : bytes) {
      crc ^= static_cast<unsigned char>(c);
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return ~crc;
  };
  auto chunk = [&](std::string& out, const std::string& typed) {
    put32(out, static_cast<uint32_t>(typed.size() - 4));
    out += typed;
    put32(out, crc32(typed));
  };
  std::string ihdr = "IHDR";
  put32(ihdr, width);
  put32(ihdr, height);
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);
  std::string png("\x89PNG\r\n\x1a\n", 8);
  chunk(png, ihdr);
  chunk(png, "IEND");
  return png;
}

TEST_F(RecognitionCliTest, BadFramesAndOptionsAreRefusedWithTheRightCode) {
  auto stub = pb::Perception::NewStub(
      grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials()));
  auto call = [&](const pb::RecognizeRequest& request, pb::RecognizeResponse* response) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + Scaled(std::chrono::seconds(60)));
    return stub->Recognize(&context, request, response);
  };
  pb::RecognizeRequest request;
  pb::DepthFrame* frame = request.mutable_frame();
  frame->set_width_px(640);
  frame->set_height_px(480);
  frame->set_encoding(pb::DEPTH_16UC1);
  frame->mutable_intrinsics()->set_fx_px(525);
  frame->mutable_intrinsics()->set_fy_px(525);
  frame->mutable_intrinsics()->set_cx_px(319.5);
  frame->mutable_intrinsics()->set_cy_px(239.5);
  frame->set_data(std::string(640 * 480 * 2 - 1, '\x10'));
  pb::RecognizeResponse response;
  grpc::Status status = call(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("expected 614400"));

  frame->set_data(std::string(640 * 480 * 2, '\x10'));
  frame->set_encoding(pb::DEPTH_ENCODING_UNSPECIFIED);
  status = call(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("DEPTH_16UC1"));

  frame->set_encoding(pb::DEPTH_16UC1);
  frame->mutable_intrinsics()->set_fx_px(0);
  EXPECT_EQ(call(request, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  frame->mutable_intrinsics()->set_fx_px(525);

  request.mutable_options()->add_models("no-such-model");
  status = call(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(status.error_message(), HasSubstr("no-such-model"));
  request.mutable_options()->clear_models();

  request.mutable_options()->set_k_neighbours(1000);
  EXPECT_EQ(call(request, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  request.mutable_options()->set_k_neighbours(0);
  for (const double bad : {-0.1, 1.5, std::nan("")}) {
    request.mutable_options()->set_min_confidence(bad);
    status = call(request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad;
    EXPECT_THAT(status.error_message(), HasSubstr("min_confidence is")) << bad;
  }
  request.mutable_options()->clear_min_confidence();
  request.mutable_options()->set_k_neighbours(0);
  request.mutable_options()->set_view_descriptor("shot");
  EXPECT_EQ(call(request, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // A frame that is one flat plane: a table with nothing on it.
  request.mutable_options()->set_view_descriptor("");
  ASSERT_TRUE(call(request, &response).ok());
  EXPECT_TRUE(response.has_support_plane());
  EXPECT_EQ(response.objects_size(), 0);
  EXPECT_EQ(response.clusters(), 0);
  // A colour image whose header claims 100,000 x 100,000 pixels is refused from its header,
  // in the service's words, before anything decodes it.
  frame->set_rgb_png(PngHeaderOnly(100000, 100000));
  request.mutable_options()->set_return_overlay(true);
  status = call(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(),
              HasSubstr("the colour image is 100000x100000; expected the depth's 640x480"));
  frame->clear_rgb_png();
  request.mutable_options()->set_return_overlay(false);

  // The CLI refuses what is not a depth image before sending it.
  const std::string colour = dir_ + "/colour.png";
  cv::imwrite(colour, cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  std::vector<std::string> args = {"recognize", colour};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult r = server_->Afford(args);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("not a depth image"));
  // A small file claiming a huge image is refused from its header, not decoded for seconds.
  const std::string bomb = dir_ + "/bomb.png";
  std::ofstream(bomb, std::ios::binary) << PngHeaderOnly(100000, 100000);
  args = {"recognize", bomb};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult bombed = server_->Afford(args);
  EXPECT_EQ(bombed.exit_code, 2);
  EXPECT_THAT(bombed.err, HasSubstr("declares 100000x100000 pixels"));
  const std::string depth = dir_ + "/no_intrinsics.png";
  WriteScene({{ModelIndex("box"), 0, 0, 0, 0, 0}}, depth, 5);
  const CommandResult no_intrinsics = server_->Afford({"recognize", depth});
  EXPECT_EQ(no_intrinsics.exit_code, 2);
  EXPECT_THAT(no_intrinsics.err, HasSubstr("--fx --fy --cx --cy"));
}

TEST(RecognitionLimitsTest, AFrameAboveTheMessageLimitNamesTheFlagThatSetsIt) {
  ServerProcess server("", {"--no-demo-models", "--view-threads", "0", "--max-message-mb", "1"});
  ASSERT_TRUE(server.Start());
  // 2 MB of noise: a PNG cannot compress it below the 1 MiB limit.
  const std::string dir = afford::testing::MakeTempDir("afford_limits_");
  cv::Mat noise(1024, 1024, CV_16UC1);
  cv::randu(noise, cv::Scalar(500), cv::Scalar(3000));
  const std::string frame = dir + "/big.png";
  ASSERT_TRUE(cv::imwrite(frame, noise));
  ASSERT_GT(fs::file_size(frame), 1u << 20);
  std::vector<std::string> args = {"recognize", frame};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult r = server.Afford(args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr("RESOURCE_EXHAUSTED: the request is larger than the server accepts"));
  EXPECT_THAT(r.err, HasSubstr("--max-message-mb"));
  fs::remove_all(dir);
}

TEST_F(RecognitionCliTest, ADeadlineStopsTheCall) {
  const std::string frame = dir_ + "/deadline.png";
  WriteScene({{ModelIndex("box"), 0, 0, 0, 0, 0}}, frame, 4);
  std::vector<std::string> args = {"recognize", frame, "--deadline-ms", "1"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult r = server_->Afford(args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("DEADLINE_EXCEEDED"));
}

}  // namespace
}  // namespace afford
