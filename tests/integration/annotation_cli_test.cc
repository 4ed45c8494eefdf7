// Part affordances through the real affordd and CLIs (issue 5): part labels on models, label
// images, first-frame pose refinement, sequence annotation from ArUco markers and the
// segmentation evaluation, on a synthetic recorded sequence with exact ground truth.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/geometry/primitives.h"
#include "sim/demo_models.h"
#include "sim/synthetic_sequence.h"
#include "tests/testing/server_process.h"
#include "tests/testing/suite_set_up.h"

namespace afford {
namespace {

using ::afford::testing::CommandResult;
using ::afford::testing::ServerProcess;
using nlohmann::json;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

constexpr int kFrames = 8;
constexpr char kIntrinsics[] = "525";

std::vector<std::string> CameraFlags() {
  return {"--fx", kIntrinsics, "--fy", kIntrinsics, "--cx", "319.5", "--cy", "239.5"};
}

std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// One server with the demo models (no views: nothing here recognises), one sequence on disk.
class AnnotationCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_set_up_.Run([] {
      dir_ = new std::string(afford::testing::MakeTempDir("afford_annotation_"));
      server_ = new ServerProcess("", {"--view-threads", "0"});
      ASSERT_TRUE(server_->Start());
      demos_ = new std::vector<DemoModel>(MakeDemoModels());
      absl::StatusOr<SyntheticSequence> sequence = SyntheticSequence::Make(DemoToolTable(*demos_));
      ASSERT_TRUE(sequence.ok()) << sequence.status();
      const std::vector<Eigen::Isometry3d> cameras =
          OrbitCameras(kFrames, 0.75, 50 * M_PI / 180, 65 * M_PI / 180, -M_PI / 2, M_PI / 2);
      const absl::Status written = WriteSequenceFiles(*sequence, cameras, Sequence(), 11);
      ASSERT_TRUE(written.ok()) << written;
    });
  }
  void SetUp() override { ASSERT_TRUE(suite_set_up_.ok()) << suite_set_up_.failures(); }
  inline static afford::testing::SuiteSetUp suite_set_up_;
  static void TearDownTestSuite() {
    delete server_;
    fs::remove_all(*dir_);
    delete dir_;
    delete demos_;
  }

  static std::string Sequence() { return *dir_ + "/sequence"; }
  static std::string Path(const std::string& name) { return *dir_ + "/" + name; }

  static json Json(const CommandResult& r) {
    EXPECT_EQ(r.exit_code, 0) << r.err << r.out;
    return r.exit_code == 0 ? json::parse(r.out) : json();
  }

  static std::string* dir_;
  static ServerProcess* server_;
  static std::vector<DemoModel>* demos_;
};

std::string* AnnotationCliTest::dir_ = nullptr;
ServerProcess* AnnotationCliTest::server_ = nullptr;
std::vector<DemoModel>* AnnotationCliTest::demos_ = nullptr;

TEST_F(AnnotationCliTest, DemoModelsCarryTheirParts) {
  // The mug: a 48-segment lathe (inside: wall and floor rings and the centre, 2 x 48 + 1;
  // outside the same) and a 32 x 12 torus handle.
  const json mug =
      Json(server_->Ctl({"--json", "model", "parts", "mug", "--out", Path("mug.png")}));
  EXPECT_EQ(mug["part_labels"]["Contain"], 97);
  EXPECT_EQ(mug["part_labels"]["Wrap-grasp"], 97);
  EXPECT_EQ(mug["part_labels"]["Grasp"], 384);
  EXPECT_EQ(mug["part_labels"]["Cut"], 0);
  const cv::Mat picture = cv::imread(Path("mug.png"));
  ASSERT_FALSE(picture.empty());
  int grasp_green = 0;
  for (int y = 0; y < picture.rows; ++y) {
    for (int x = 0; x < picture.cols; ++x) {
      const cv::Vec3b p = picture.at<cv::Vec3b>(y, x);  // shaded palette green: (0, g, 0)
      grasp_green += p[0] == 0 && p[2] == 0 && p[1] > 100;
    }
  }
  EXPECT_GT(grasp_green, 500);
  const json knife = Json(server_->Ctl({"--json", "model", "parts", "knife"}));
  EXPECT_EQ(knife["part_labels"]["Cut"], 8);
  EXPECT_EQ(knife["part_labels"]["Grasp"], 8);
  const CommandResult box = server_->Ctl({"--json", "model", "parts", "box"});
  EXPECT_EQ(box.exit_code, 1);
  EXPECT_THAT(box.out, HasSubstr("FAILED_PRECONDITION"));
}

TEST_F(AnnotationCliTest, PartLabelsComeWithAMeshOrNotAtAll) {
  // A cube with a label file: one label per vertex of the file.
  const std::string cube =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
      "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
  std::ofstream(Path("cube.obj")) << cube;
  std::ofstream(Path("short.txt")) << "grasp\ngrasp\n";
  std::ofstream(Path("cube.txt")) << "grasp\ngrasp\ngrasp\ngrasp\npound\npound\npound\npound\n";
  const int before =
      static_cast<int>(Json(server_->Ctl({"--json", "model", "list"}))["models"].size());
  const CommandResult bad = server_->Ctl({"--json", "model", "add", Path("cube.obj"), "--units",
                                          "cm", "--parts-file", Path("short.txt")});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.out, HasSubstr("label file has 2 labels; the mesh file has 8 vertices"));
  EXPECT_EQ(Json(server_->Ctl({"--json", "model", "list"}))["models"].size(), before);
  const json added =
      Json(server_->Ctl({"--json", "model", "add", Path("cube.obj"), "--units", "cm", "--name",
                         "labelled_cube", "--parts-file", Path("cube.txt")}));
  EXPECT_EQ(added["part_labels"]["Grasp"], 4);
  EXPECT_EQ(added["part_labels"]["Pound"], 4);
  EXPECT_EQ(added["has_part_labels"], true);
}

TEST_F(AnnotationCliTest, RenderedLabelsOfTheTruePosesAreTheGroundTruth) {
  const std::string truth = Sequence() + "/truth/first_poses.json";
  for (const char* d : {"pred", "points", "gt0"}) fs::create_directories(Path(d));
  const CommandResult rendered = server_->Afford(
      Concat({"labels", truth, "--out", Path("pred/000000.png"), "--index-out", Path("index.png")},
             CameraFlags()));
  ASSERT_EQ(rendered.exit_code, 0) << rendered.err;
  fs::copy_file(Sequence() + "/truth/labels/000000.png", Path("gt0/000000.png"),
                fs::copy_options::overwrite_existing);
  const json eval =
      Json(server_->Ctl({"--json", "eval", "segmentation", Path("pred"), Path("gt0")}));
  EXPECT_EQ(eval["images"], 1);
  // The same poses through JSON and gRPC; the server draws its stored (float) meshes, the
  // truth the in-memory (double) ones: a few pixels on edges may differ.
  EXPECT_GE(eval["mean_iou"].get<double>(), 0.999);
  for (const char* label :
       {"Background", "Contain", "Cut", "Grasp", "Pound", "Scoop", "Support", "Wrap-grasp"}) {
    EXPECT_TRUE(eval["iou"].contains(label)) << label;
  }
  // The index image holds label values 0..9 where the palette image has their colours.
  const cv::Mat index = cv::imread(Path("index.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(index.type(), CV_8UC1);
  double max_value = 0;
  cv::minMaxLoc(index, nullptr, &max_value);
  EXPECT_LE(max_value, 9);
  EXPECT_GE(max_value, 8);  // Wrap-grasp on the mug and bowl
  // The paper's point projection leaves most object pixels empty on these coarse meshes.
  const CommandResult points_run = server_->Afford(
      Concat({"labels", truth, "--points", "--out", Path("points/000000.png")}, CameraFlags()));
  ASSERT_EQ(points_run.exit_code, 0) << points_run.err;
  const json points =
      Json(server_->Ctl({"--json", "eval", "segmentation", Path("points"), Path("gt0")}));
  EXPECT_LT(points["iou"]["Support"].get<double>(), 0.2);
}

TEST_F(AnnotationCliTest, IcpRefinesRoughFirstFramePoses) {
  // The truth moved by 1.2 cm and turned by 5 degrees about the camera's y axis.
  std::ifstream in(Sequence() + "/truth/first_poses.json");
  json truth = json::parse(in);
  json rough = truth;
  const double c = std::cos(5 * M_PI / 180), s = std::sin(5 * M_PI / 180);
  for (json& o : rough["objects"]) {
    json& m = o["camera_from_object"];
    json turned = m;
    for (int col = 0; col < 3; ++col) {
      turned[0][col] = c * m[0][col].get<double>() + s * m[2][col].get<double>();
      turned[2][col] = -s * m[0][col].get<double>() + c * m[2][col].get<double>();
    }
    turned[0][3] = m[0][3].get<double>() + 0.012;
    m = turned;
  }
  std::ofstream(Path("rough.json")) << rough.dump();
  const CommandResult r =
      server_->Ctl(Concat({"--json", "annotate", "first", Sequence() + "/depth/000000.png", "--rgb",
                           Sequence() + "/rgb/000000.png", "--poses", Path("rough.json"), "--out",
                           Path("refined.json"), "--overlay", Path("overlay.png")},
                          CameraFlags()));
  const json refined = Json(r);
  ASSERT_EQ(refined["objects"].size(), truth["objects"].size());
  for (size_t i = 0; i < truth["objects"].size(); ++i) {
    const json& a = refined["objects"][i]["camera_from_object"];
    const json& b = truth["objects"][i]["camera_from_object"];
    double offset = 0;
    for (int row = 0; row < 3; ++row) {
      offset += std::pow(a[row][3].get<double>() - b[row][3].get<double>(), 2);
    }
    // Within 5 mm of the truth from 12 mm away (the bowl slides round its axis freely).
    EXPECT_LT(std::sqrt(offset), 0.005) << refined["objects"][i]["model"];
    EXPECT_GT(refined["objects"][i]["icp"]["fitness"].get<double>(), 0.9);
  }
  EXPECT_FALSE(cv::imread(Path("overlay.png")).empty());

  // A rough pose on the command line instead: the hammer 1 cm off, its angles rounded.
  const json& hammer = truth["objects"][1];
  ASSERT_EQ(hammer["model"], "hammer");
  const json& m = hammer["camera_from_object"];
  auto at = [&](int r, int c) { return m[r][c].get<double>(); };
  const double yaw = std::atan2(at(1, 0), at(0, 0)) * 180 / M_PI;
  const double pitch = std::asin(-at(2, 0)) * 180 / M_PI;
  const double roll = std::atan2(at(2, 1), at(2, 2)) * 180 / M_PI;
  char place[160];
  std::snprintf(place, sizeof place, "hammer:%.3f,%.3f,%.3f,%.0f,%.0f,%.0f", at(0, 3) + 0.01,
                at(1, 3), at(2, 3), roll, pitch, yaw);
  const json placed =
      Json(server_->Ctl(Concat({"--json", "annotate", "first", Sequence() + "/depth/000000.png",
                                "--place", place, "--out", Path("placed.json")},
                               CameraFlags())));
  ASSERT_EQ(placed["objects"].size(), 1u);
  const json& found = placed["objects"][0]["camera_from_object"];
  double miss = 0;
  for (int row = 0; row < 3; ++row) miss += std::pow(found[row][3].get<double>() - at(row, 3), 2);
  EXPECT_LT(std::sqrt(miss), 0.003);

  // A step move without ICP moves by exactly the step.
  const json stepped = Json(
      server_->Ctl(Concat({"--json", "annotate", "first", Sequence() + "/depth/000000.png",
                           "--poses", Sequence() + "/truth/first_poses.json", "--no-icp", "--nudge",
                           "knife:0.01,0,-0.002,0,0,0", "--out", Path("stepped.json")},
                          CameraFlags())));
  const json& knife_truth = truth["objects"][2]["camera_from_object"];
  const json& knife_stepped = stepped["objects"][2]["camera_from_object"];
  EXPECT_NEAR(knife_stepped[0][3].get<double>(), knife_truth[0][3].get<double>() + 0.01, 1e-9);
  EXPECT_NEAR(knife_stepped[2][3].get<double>(), knife_truth[2][3].get<double>() - 0.002, 1e-9);
  EXPECT_NEAR(knife_stepped[1][1].get<double>(), knife_truth[1][1].get<double>(), 1e-9);
}

TEST_F(AnnotationCliTest, ASequenceIsAnnotatedFromItsMarkers) {
  const json summary = Json(server_->Ctl(Concat(
      {"--json", "annotate", "sequence", Sequence(), "--poses",
       Sequence() + "/truth/first_poses.json", "--marker-length", "0.05", "--out", Path("dataset")},
      CameraFlags())));
  EXPECT_EQ(summary["frames"], kFrames);
  EXPECT_EQ(summary["annotated"], kFrames);
  for (const char* sub : {"rgb", "depth", "labels", "label_index", "poses"}) {
    int files = 0;
    for (const auto& e : fs::directory_iterator(Path("dataset") + "/" + sub))
      files += e.is_regular_file();
    EXPECT_EQ(files, kFrames) << sub;
  }
  std::ifstream pose_file(Path("dataset/poses/000003.json"));
  const json pose = json::parse(pose_file);
  EXPECT_EQ(pose["camera_found"], true);
  EXPECT_EQ(pose["objects"].size(), 6u);
  EXPECT_GE(pose["markers_used"].size(), 4u);
  const json eval = Json(server_->Ctl(
      {"--json", "eval", "segmentation", Path("dataset/labels"), Sequence() + "/truth/labels"}));
  EXPECT_EQ(eval["images"], kFrames);
  EXPECT_GE(eval["mean_iou"].get<double>(), 0.95);

  // With ICP on every frame too: still every frame, and as good.
  const json refined =
      Json(server_->Ctl(Concat({"--json", "annotate", "sequence", Sequence(), "--poses",
                                Sequence() + "/truth/first_poses.json", "--marker-length", "0.05",
                                "--refine-every-frame", "--out", Path("dataset_icp")},
                               CameraFlags())));
  EXPECT_EQ(refined["annotated"], kFrames);
  std::ifstream refined_pose(Path("dataset_icp/poses/000003.json"));
  EXPECT_TRUE(json::parse(refined_pose).contains("objects_refined"));
  const json eval_icp =
      Json(server_->Ctl({"--json", "eval", "segmentation", Path("dataset_icp/labels"),
                         Sequence() + "/truth/labels"}));
  EXPECT_GE(eval_icp["mean_iou"].get<double>(), 0.95);
}

TEST_F(AnnotationCliTest, BadAnnotationInputGetsClearErrors) {
  const std::vector<std::string> base = {"--json",   "annotate",
                                         "sequence", Sequence(),
                                         "--poses",  Sequence() + "/truth/first_poses.json",
                                         "--out",    Path("bad")};
  CommandResult r = server_->Ctl(Concat(
      Concat(base, {"--marker-length", "0.05", "--dictionary", "DICT_9X9_5"}), CameraFlags()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("INVALID_ARGUMENT"));
  EXPECT_THAT(r.out, HasSubstr("unknown marker dictionary 'DICT_9X9_5'"));
  // Another dictionary: the printed 4x4 markers are not found in the first frame.
  r = server_->Ctl(Concat(Concat(base, {"--marker-length", "0.05", "--dictionary", "DICT_6X6_250"}),
                          CameraFlags()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("FAILED_PRECONDITION"));
  EXPECT_THAT(r.out, HasSubstr("shows no marker"));
  r = server_->Ctl(Concat(Concat(base, {"--marker-length", "-1"}), CameraFlags()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("marker_length_m"));
  // A model that is not registered.
  std::ofstream(Path("ghost.json"))
      << R"({"objects": [{"model": "ghost", "camera_from_object": [[1,0,0,0],[0,1,0,0],[0,0,1,0.6],[0,0,0,1]]}]})";
  r = server_->Ctl(Concat({"--json", "annotate", "sequence", Sequence(), "--poses",
                           Path("ghost.json"), "--out", Path("bad"), "--marker-length", "0.05"},
                          CameraFlags()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("NOT_FOUND"));
  // A label image with a colour outside the palette.
  fs::create_directories(Path("odd"));
  cv::Mat odd(4, 4, CV_8UC3, cv::Scalar(10, 200, 90));
  cv::imwrite(Path("odd/000000.png"), odd);
  r = server_->Ctl({"--json", "eval", "segmentation", Path("odd"), Sequence() + "/truth/labels"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("no label colour"));
}

}  // namespace
}  // namespace afford
