// Colour through the real affordd and the real afford CLI: a tin registered from a PLY whose
// vertices carry its colour (red), frames of it and of a look-alike of the same shape in blue,
// each sent with its colour image. Depth alone cannot tell them
// apart; the colours can.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "core/geometry/primitives.h"
#include "core/stable_poses/model_analysis.h"
#include "sim/synthetic_scene.h"
#include "tests/testing/server_process.h"
#include "tests/testing/suite_set_up.h"

namespace afford {
namespace {

using ::afford::testing::CommandResult;
using ::afford::testing::ServerProcess;
using nlohmann::json;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

const std::vector<std::string> kIntrinsics = {"--fx",  "525",  "--fy",  "525",           "--cx",
                                              "319.5", "--cy", "239.5", "--depth-scale", "1000"};
constexpr Rgb kRed{200, 40, 40}, kBlue{40, 60, 200};

// ASCII PLY of `mesh` with a colour per vertex.
std::string ColouredPly(const TriangleMesh& mesh, const std::vector<Rgb>& colours) {
  std::string out =
      absl::StrCat("ply\nformat ascii 1.0\nelement vertex ", mesh.vertices.size(),
                   "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
                   "property uchar green\nproperty uchar blue\nelement face ",
                   mesh.faces.size(), "\nproperty list uchar int vertex_indices\nend_header\n");
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Eigen::Vector3d& p = mesh.vertices[v];
    absl::StrAppend(&out, p.x(), " ", p.y(), " ", p.z(), " ", colours[v].r, " ", colours[v].g, " ",
                    colours[v].b, "\n");
  }
  for (const Eigen::Vector3i& f : mesh.faces)
    absl::StrAppend(&out, "3 ", f[0], " ", f[1], " ", f[2], "\n");
  return out;
}

// A tin as an OBJ whose colours are in its material library and texture beside it, as the YCB
// meshes come: its texture is red above and blue below, its side's texture coordinates run
// from v = 0 at the bottom to 1 at the top. Writes NAME.obj, NAME.mtl and, unless
// `with_texture` is false, NAME.png into `dir`.
void WriteTexturedTin(const std::string& dir, const std::string& name, bool with_texture) {
  constexpr int kSides = 24;
  constexpr double kRadius = 0.04, kHeight = 0.12;
  std::string obj = absl::StrCat("mtllib ", name, ".mtl\n");
  for (int ring = 0; ring < 2; ++ring) {
    for (int i = 0; i < kSides; ++i) {
      const double angle = 2 * M_PI * i / kSides;
      absl::StrAppend(&obj, "v ", kRadius * std::cos(angle), " ", kRadius * std::sin(angle), " ",
                      ring * kHeight, "\n");
    }
  }
  absl::StrAppend(&obj, "v 0 0 0\nv 0 0 ", kHeight, "\nvt 0.5 0\nvt 0.5 1\n");
  absl::StrAppend(&obj, "usemtl tin\n");
  const int bottom_centre = 2 * kSides + 1, top_centre = 2 * kSides + 2;
  for (int i = 0; i < kSides; ++i) {
    const int b0 = i + 1, b1 = (i + 1) % kSides + 1, t0 = b0 + kSides, t1 = b1 + kSides;
    absl::StrAppend(&obj, "f ", b0, "/1 ", b1, "/1 ", t1, "/2\n", "f ", b0, "/1 ", t1, "/2 ", t0,
                    "/2\n", "f ", top_centre, "/2 ", t0, "/2 ", t1, "/2\n", "f ", bottom_centre,
                    "/1 ", b1, "/1 ", b0, "/1\n");
  }
  std::ofstream(dir + "/" + name + ".obj") << obj;
  std::ofstream(dir + "/" + name + ".mtl") << "newmtl tin\nKd 1 1 1\nmap_Kd " << name << ".png\n";
  if (!with_texture) return;
  cv::Mat texture(2, 1, CV_8UC3);
  texture.at<cv::Vec3b>(0, 0) = cv::Vec3b(kRed.b, kRed.g, kRed.r);
  texture.at<cv::Vec3b>(1, 0) = cv::Vec3b(kBlue.b, kBlue.g, kBlue.r);
  ASSERT_TRUE(cv::imwrite(dir + "/" + name + ".png", texture));
}

class ColourCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_set_up_.Run([] {
      dir_ = afford::testing::MakeTempDir("afford_colour_");
      server_ = new ServerProcess("", {"--no-demo-models"});
      ASSERT_TRUE(server_->Start());
      const TriangleMesh cylinder = MakeCylinder(0.04, 0.12, 48);
      const std::string ply =
          ColouredPly(cylinder, std::vector<Rgb>(cylinder.vertices.size(), kRed));
      std::ofstream(dir_ + "/red_tin.ply", std::ios::binary) << ply;
      const CommandResult added = server_->Ctl({"model", "add", dir_ + "/red_tin.ply", "--wait"});
      ASSERT_EQ(added.exit_code, 0) << added.err;
      ModelAnalysisOptions options;
      options.import.format = "ply";
      auto analysis = AnalyzeModel(ply, options);
      ASSERT_TRUE(analysis.ok()) << analysis.status();
      mesh_ = analysis->imported.mesh;
      poses_ = analysis->stable;
      for (size_t i = 0; i < poses_.poses.size(); ++i)
        if (poses_.poses[i].up.z() > 0.98) upright_ = static_cast<int>(i);
      ASSERT_GE(upright_, 0);
    });
  }
  void SetUp() override { ASSERT_TRUE(suite_set_up_.ok()) << suite_set_up_.failures(); }
  inline static afford::testing::SuiteSetUp suite_set_up_;
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    fs::remove_all(dir_);
  }

  // A frame of the tin upright, painted `paint`, with a Kinect's noise: writes NAME-depth.png
  // and NAME-colour.png.
  static void WriteFrame(const std::string& name, Rgb paint) {
    const std::vector<Rgb> faces(mesh_.faces.size(), paint);
    SceneOptions options;
    options.seed = 5;
    auto scene = RenderScene({{&mesh_, &poses_, &faces}}, {{0, upright_, 0, 0, 0.4, 0}}, options);
    ASSERT_TRUE(scene.ok()) << scene.status();
    auto png = EncodeDepthPng(scene->depth_mm, 640, 480);
    ASSERT_TRUE(png.ok());
    std::ofstream(Path(name, "depth"), std::ios::binary) << *png;
    cv::Mat bgr(480, 640, CV_8UC3);
    for (int y = 0; y < 480; ++y) {
      for (int x = 0; x < 640; ++x) {
        const Rgb& c = scene->colour.At(x, y);
        bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(c.b, c.g, c.r);
      }
    }
    ASSERT_TRUE(cv::imwrite(Path(name, "colour"), bgr));
    WritePcd(dir_ + "/" + name + ".pcd", scene->depth_mm, scene->colour);
  }
  // The frame as an organised binary PCD cloud with its colours (`x y z rgb`), as PCL writes
  // a Kinect's: the kIntrinsics camera, NaN where the depth is missing.
  static void WritePcd(const std::string& path, const std::vector<uint16_t>& depth_mm,
                       const ColourImage& colour) {
    std::ofstream out(path, std::ios::binary);
    out << "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
           "WIDTH 640\nHEIGHT 480\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 307200\nDATA binary\n";
    for (int y = 0; y < 480; ++y) {
      for (int x = 0; x < 640; ++x) {
        const float z = depth_mm[y * 640 + x] * 0.001f;
        const float nan = std::numeric_limits<float>::quiet_NaN();
        const float point[3] = {z > 0 ? (x - 319.5f) * z / 525 : nan,
                                z > 0 ? (y - 239.5f) * z / 525 : nan, z > 0 ? z : nan};
        const Rgb& c = colour.At(x, y);
        const uint32_t rgb = (255u << 24) | (uint32_t{c.r} << 16) | (uint32_t{c.g} << 8) | c.b;
        out.write(reinterpret_cast<const char*>(point), sizeof(point));
        out.write(reinterpret_cast<const char*>(&rgb), sizeof(rgb));
      }
    }
  }
  static std::string Path(const std::string& name, const std::string& kind) {
    return dir_ + "/" + name + "-" + kind + ".png";
  }

  // `afford --json recognize` of frame `name`, with its colour image unless `colour` is false.
  static json Recognize(const std::string& name, bool colour,
                        const std::vector<std::string>& flags = {}) {
    std::vector<std::string> args = {"--json", "recognize", Path(name, "depth")};
    args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
    if (colour) args.insert(args.end(), {"--rgb", Path(name, "colour")});
    args.insert(args.end(), flags.begin(), flags.end());
    const CommandResult r = server_->Afford(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? json::parse(r.out) : json();
  }

  static std::string dir_;
  static ServerProcess* server_;
  static TriangleMesh mesh_;
  static StablePoseResult poses_;
  static int upright_;
};
std::string ColourCliTest::dir_;
ServerProcess* ColourCliTest::server_ = nullptr;
TriangleMesh ColourCliTest::mesh_;
StablePoseResult ColourCliTest::poses_;
int ColourCliTest::upright_ = -1;

TEST_F(ColourCliTest, ModelShowSaysTheMeshsColoursAreUsed) {
  const CommandResult shown = server_->Ctl({"--json", "model", "show", "red_tin"});
  ASSERT_EQ(shown.exit_code, 0) << shown.err;
  EXPECT_EQ(json::parse(shown.out)["coloured_vertices"], mesh_.vertices.size());
  const CommandResult text = server_->Ctl({"model", "show", "red_tin"});
  EXPECT_THAT(text.out, HasSubstr("colours: " + std::to_string(mesh_.vertices.size()) +
                                  " vertices, checked against frames' colour images"));
}

TEST_F(ColourCliTest, TheTinSeenInItsColoursIsNamedWithTheirAgreement) {
  WriteFrame("red", kRed);
  const json answer = Recognize("red", true);
  ASSERT_EQ(answer["objects"].size(), 1u) << answer.dump(1);
  const json& tin = answer["objects"][0];
  EXPECT_EQ(tin["model"], "red_tin");
  EXPECT_GT(tin["colour"]["pixels_compared"].get<int>(), 500);
  EXPECT_GT(tin["colour"]["agreement"].get<double>(), 0.95);
  EXPECT_TRUE(answer["unknown_objects"].empty());
}

TEST_F(ColourCliTest, ALookAlikeOfAnotherColourComesBackUnknownSayingSo) {
  WriteFrame("blue", kBlue);
  const json answer = Recognize("blue", true);
  EXPECT_TRUE(answer["objects"].empty()) << answer.dump(1);
  ASSERT_EQ(answer["unknown_objects"].size(), 1u);
  const json& unknown = answer["unknown_objects"][0];
  EXPECT_EQ(unknown["resembled_model"], "red_tin");
  EXPECT_THAT(unknown["reason"].get<std::string>(),
              HasSubstr("but the frame's colours are not its"));
  EXPECT_THAT(unknown["reason"].get<std::string>(), HasSubstr("< min_colour_agreement 0.5)"));
  EXPECT_GT(unknown["resembled_colour"]["pixels_compared"].get<int>(), 500);
  EXPECT_EQ(unknown["resembled_colour"]["agreement"].get<double>(), 0);
}

TEST_F(ColourCliTest, DepthAloneOrWithTheCheckOffNamesTheLookAlike) {
  WriteFrame("blue", kBlue);
  const json depth_only = Recognize("blue", false);
  ASSERT_EQ(depth_only["objects"].size(), 1u) << depth_only.dump(1);
  EXPECT_EQ(depth_only["objects"][0]["model"], "red_tin");
  EXPECT_TRUE(depth_only["objects"][0]["colour"].is_null());
  const json unchecked = Recognize("blue", true, {"--min-colour-agreement", "0"});
  ASSERT_EQ(unchecked["objects"].size(), 1u) << unchecked.dump(1);
  EXPECT_EQ(unchecked["objects"][0]["colour"]["agreement"].get<double>(), 0)
      << "measured and reported, not acted on";
}

// A PCD cloud carries its own colours: they are checked as a colour image would be, unless
// --no-pcd-colours.
TEST_F(ColourCliTest, APcdCloudsOwnColoursAreChecked) {
  WriteFrame("red", kRed);
  WriteFrame("blue", kBlue);
  auto recognize = [](const std::string& name, const std::vector<std::string>& flags) {
    std::vector<std::string> args = {"--json", "recognize", dir_ + "/" + name + ".pcd"};
    args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end() - 2);  // no --depth-scale
    args.insert(args.end(), flags.begin(), flags.end());
    const CommandResult r = server_->Afford(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? json::parse(r.out) : json();
  };
  const json red = recognize("red", {});
  ASSERT_EQ(red["objects"].size(), 1u) << red.dump(1);
  EXPECT_EQ(red["objects"][0]["model"], "red_tin");
  EXPECT_GT(red["objects"][0]["colour"]["agreement"].get<double>(), 0.95);

  const json blue = recognize("blue", {});
  EXPECT_TRUE(blue["objects"].empty()) << blue.dump(1);
  ASSERT_EQ(blue["unknown_objects"].size(), 1u);
  EXPECT_THAT(blue["unknown_objects"][0]["reason"].get<std::string>(),
              HasSubstr("but the frame's colours are not its"));

  const json depth_only = recognize("blue", {"--no-pcd-colours"});
  ASSERT_EQ(depth_only["objects"].size(), 1u) << depth_only.dump(1);
  EXPECT_EQ(depth_only["objects"][0]["model"], "red_tin");
  EXPECT_TRUE(depth_only["objects"][0]["colour"].is_null());
  // A colour image given beside the cloud is the one checked.
  const json given = recognize("blue", {"--rgb", Path("red", "colour")});
  ASSERT_EQ(given["objects"].size(), 1u) << given.dump(1);
  EXPECT_GT(given["objects"][0]["colour"]["agreement"].get<double>(), 0.95);
}

TEST_F(ColourCliTest, ExplainSaysHowMuchOfTheSurfaceHasTheModelsColour) {
  WriteFrame("red", kRed);
  std::vector<std::string> args = {"recognize", Path("red", "depth"), "--rgb",
                                   Path("red", "colour"), "--explain"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  const CommandResult r = server_->Afford(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("named red_tin"));
  EXPECT_THAT(r.out, HasSubstr("pixels of its surface have its colour")) << r.out;
}

// An OBJ's texture colours its vertices through the CLI: the model has the colours of all its
// 50 vertices; sent as it is, or without its texture, it has none and is registered all the same.
TEST_F(ColourCliTest, AnObjsMaterialColoursAreBakedIntoItsVerticesOnUpload) {
  WriteTexturedTin(dir_, "textured_tin", true);
  const CommandResult added =
      server_->Ctl({"--json", "model", "add", dir_ + "/textured_tin.obj", "--wait"});
  ASSERT_EQ(added.exit_code, 0) << added.err;
  EXPECT_EQ(
      json::parse(added.out)["material_colours"],
      json::parse(R"({"baked_vertices": 50, "files": ["textured_tin.mtl", "textured_tin.png"]})"));
  const json shown = json::parse(server_->Ctl({"--json", "model", "show", "textured_tin"}).out);
  EXPECT_EQ(shown["coloured_vertices"], 50);

  const CommandResult as_is = server_->Ctl(
      {"model", "add", dir_ + "/textured_tin.obj", "--name", "plain_tin", "--no-material-colours"});
  ASSERT_EQ(as_is.exit_code, 0) << as_is.err;
  EXPECT_EQ(
      json::parse(server_->Ctl({"--json", "model", "show", "plain_tin"}).out)["coloured_vertices"],
      0);

  WriteTexturedTin(dir_, "untextured_tin", false);
  const CommandResult without = server_->Ctl({"model", "add", dir_ + "/untextured_tin.obj"});
  ASSERT_EQ(without.exit_code, 0) << without.err;
  EXPECT_THAT(without.err, HasSubstr("warning: its material colours are not used: the texture "
                                     "'untextured_tin.png' (map_Kd) cannot be read"));
  EXPECT_EQ(
      json::parse(
          server_->Ctl({"--json", "model", "show", "untextured_tin"}).out)["coloured_vertices"],
      0);
  // A glass's material is transparent: a camera sees what is behind it, not its colour.
  std::ofstream(dir_ + "/glass.obj") << "mtllib glass.mtl\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\n"
                                        "v 0 0 0.1\nusemtl glass\nf 1 3 2\nf 1 2 4\nf 1 4 3\n"
                                        "f 2 3 4\n";
  std::ofstream(dir_ + "/glass.mtl") << "newmtl glass\nKd 0.48 0.64 0.64\nd 0.2\n";
  const CommandResult glass = server_->Ctl({"model", "add", dir_ + "/glass.obj"});
  ASSERT_EQ(glass.exit_code, 0) << glass.err;
  EXPECT_THAT(glass.err, HasSubstr("warning: its material colours are not used: the OBJ's "
                                   "material 'glass' is transparent (opacity 0.2)"));
  EXPECT_EQ(
      json::parse(server_->Ctl({"--json", "model", "show", "glass"}).out)["coloured_vertices"], 0);
  // The other tests see the red tin alone.
  for (const char* name : {"textured_tin", "plain_tin", "untextured_tin", "glass"})
    EXPECT_EQ(server_->Ctl({"model", "rm", name}).exit_code, 0) << name;
}

TEST_F(ColourCliTest, BadColourOptionsAndImagesAreRefusedInWords) {
  WriteFrame("red", kRed);
  std::vector<std::string> args = {"recognize",           Path("red", "depth"),     "--rgb",
                                   Path("red", "colour"), "--min-colour-agreement", "1.5"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  CommandResult r = server_->Afford(args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("min_colour_agreement is 1.5; expected 0..1"));
  EXPECT_THAT(r.err, HasSubstr("INVALID_ARGUMENT"));
  // A colour image of another size than the depth, checked when a model with colours is.
  const cv::Mat small(240, 320, CV_8UC3, cv::Scalar(40, 40, 200));
  ASSERT_TRUE(cv::imwrite(dir_ + "/small.png", small));
  args = {"recognize", Path("red", "depth"), "--rgb", dir_ + "/small.png"};
  args.insert(args.end(), kIntrinsics.begin(), kIntrinsics.end());
  r = server_->Afford(args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("the colour image is 320x240; expected the depth's 640x480"));
}

}  // namespace
}  // namespace afford
