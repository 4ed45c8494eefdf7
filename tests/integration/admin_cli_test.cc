// The real affordd on loopback, driven by the real affordctl.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "affordance/v1/affordance.grpc.pb.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "tests/testing/server_process.h"

namespace afford {
namespace {

using ::afford::testing::CommandResult;
using ::afford::testing::ServerProcess;
using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

class AdminCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = afford::testing::MakeTempDir("affordctl_files_");
    server_ = std::make_unique<ServerProcess>("", std::vector<std::string>{"--no-demo-models"});
    ASSERT_TRUE(server_->Start()) << "affordd did not start";
  }
  void TearDown() override {
    server_.reset();
    fs::remove_all(dir_);
  }

  std::string Write(const std::string& name, const std::string& bytes) {
    const std::string path = dir_ + "/" + name;
    fs::create_directories(fs::path(path).parent_path());
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
  }

  json Json(const CommandResult& r) {
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out);
  }

  int ModelCount() {
    CommandResult r = server_->Ctl({"--json", "model", "list"});
    return static_cast<int>(Json(r)["models"].size());
  }

  std::string dir_;
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(AdminCliTest, AddWaitReturnsOnceTheViewsAreReady) {
  const std::string box = Write("crate.ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.3, 0.2, 0.1})));
  // A bad wait is refused before anything is added.
  EXPECT_EQ(server_->Ctl({"model", "add", box, "--wait", "--wait-s", "0"}).exit_code, 2);
  EXPECT_EQ(ModelCount(), 0);
  const CommandResult add = server_->Ctl({"model", "add", box, "--wait"});
  ASSERT_EQ(add.exit_code, 0) << add.err;
  const json list = Json(server_->Ctl({"--json", "model", "list"}));
  ASSERT_EQ(list["models"].size(), 1u);
  EXPECT_EQ(list["models"][0]["recognition_views"], "ready");
  EXPECT_EQ(list["views_pending"], 0);
  const CommandResult text = server_->Ctl({"model", "list"});
  EXPECT_NE(text.out.find("1 models, 0 with recognition views pending"), std::string::npos)
      << text.out;
}

TEST_F(AdminCliTest, AddListShowDelete) {
  const std::string box = Write("crate.ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.3, 0.2, 0.1})));
  CommandResult add = server_->Ctl({"--json", "model", "add", box, "--category", "box"});
  json added = Json(add);
  EXPECT_EQ(added["name"], "crate");
  EXPECT_EQ(added["category"], "box");
  EXPECT_EQ(added["replaced"], false);
  ASSERT_EQ(added["stable_poses"].size(), 6u);

  json list = Json(server_->Ctl({"--json", "model", "list"}));
  ASSERT_EQ(list["models"].size(), 1u);
  EXPECT_EQ(list["models"][0]["name"], "crate");
  EXPECT_EQ(list["models"][0]["stable_pose_count"], 6);

  json shown = Json(server_->Ctl({"--json", "model", "show", "crate"}));
  double total = 0;
  for (const json& pose : shown["stable_poses"]) {
    ASSERT_EQ(pose["up"].size(), 3u);
    total += pose["probability"].get<double>();
  }
  EXPECT_NEAR(total, 1.0, 1e-9);
  // The largest faces first: up is +-Z for poses 0 and 1.
  EXPECT_NEAR(std::abs(shown["stable_poses"][0]["up"][2].get<double>()), 1.0, 1e-6);
  EXPECT_NEAR(shown["stable_poses"][0]["com_height_m"].get<double>(), 0.05, 1e-6);
  EXPECT_EQ(shown["mass"]["watertight"], true);
  EXPECT_NEAR(shown["mass"]["volume_m3"].get<double>(), 0.006, 1e-8);

  CommandResult text = server_->Ctl({"model", "show", "crate"});
  EXPECT_EQ(text.exit_code, 0);
  EXPECT_THAT(text.out, HasSubstr("stable poses: 6"));

  EXPECT_EQ(server_->Ctl({"model", "rm", "crate"}).exit_code, 0);
  CommandResult gone = server_->Ctl({"model", "show", "crate"});
  EXPECT_EQ(gone.exit_code, 1);
  EXPECT_THAT(gone.err, HasSubstr("NOT_FOUND"));
  EXPECT_EQ(ModelCount(), 0);
}

TEST_F(AdminCliTest, DuplicatesAreAlreadyExistsUnlessReplaced) {
  const std::string can = Write("can.ply", WritePlyBinary(MakeCylinder(0.03, 0.1, 24)));
  ASSERT_EQ(server_->Ctl({"model", "add", can}).exit_code, 0);
  CommandResult same_name = server_->Ctl(
      {"--json", "model", "add", Write("other.ply", WritePlyBinary(MakeCylinder(0.04, 0.1, 24))),
       "--name", "can"});
  EXPECT_EQ(same_name.exit_code, 1);
  EXPECT_EQ(json::parse(same_name.out)["error"]["code"], "ALREADY_EXISTS");
  CommandResult same_mesh = server_->Ctl({"model", "add", can, "--name", "can2"});
  EXPECT_EQ(same_mesh.exit_code, 1);
  EXPECT_THAT(same_mesh.err, HasSubstr("ALREADY_EXISTS"));
  EXPECT_THAT(same_mesh.err, HasSubstr("registered as 'can'"));
  EXPECT_EQ(ModelCount(), 1);

  const std::string taller = Write("taller.ply", WritePlyBinary(MakeCylinder(0.03, 0.3, 24)));
  json replaced =
      Json(server_->Ctl({"--json", "model", "add", taller, "--name", "can", "--replace"}));
  EXPECT_EQ(replaced["replaced"], true);
  EXPECT_NEAR(replaced["bbox_max"][2].get<double>(), 0.3, 1e-6);
  EXPECT_EQ(ModelCount(), 1);
}

TEST_F(AdminCliTest, EveryKindOfBadMeshIsInvalidArgumentAndChangesNothing) {
  ASSERT_EQ(server_
                ->Ctl({"model", "add",
                       Write("good.ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.1, 0.1})))})
                .exit_code,
            0);
  std::vector<std::pair<std::string, std::string>> bad = {
      {"empty.obj", ""},
      {"notes.xyz", "1 2 3\n"},
      {"garbage.ply", "ply\nformat ascii 1.0\nelement vertex banana\n"},
      {"noface.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"},
      {"nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"},
      {"index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"},
      {"index.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 9\n"},
      {"flat.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"},
      {"line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"},
      {"huge.obj",
       "v 0 0 0\nv 900 0 0\nv 0 900 0\nv 0 0 900\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"},
  };
  // Hostile files that crashed or swelled the server: each is refused in its own words, and the
  // server goes on serving (ModelCount below asks it).
  std::string chain = "{\"asset\":{\"version\":\"2.0\"},\"nodes\":[";
  for (int i = 0; i < 100000; ++i) chain += "{\"children\":[" + std::to_string(i + 1) + "]},";
  chain += "{}]}";
  const std::vector<std::tuple<std::string, std::string, std::string>> hostile = {
      {"deep.gltf", "{\"a\":" + std::string(200000, '[') + std::string(200000, ']') + "}",
       "nests deeper than 64 levels"},
      {"chain.gltf", chain, "node hierarchy nests deeper than 256 levels"},
      {"liar.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 100000000\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n",
       "declares 100000000 vertex elements"},
  };
  for (const auto& [name, bytes, message] : hostile) bad.emplace_back(name, bytes);
  for (const auto& [name, bytes] : bad) {
    CommandResult r = server_->Ctl({"--json", "model", "add", Write(name, bytes)});
    EXPECT_EQ(r.exit_code, 1) << name;
    ASSERT_FALSE(r.out.empty()) << name << ": " << r.err;
    const json error = json::parse(r.out)["error"];
    EXPECT_EQ(error["code"], "INVALID_ARGUMENT") << name << ": " << error;
    EXPECT_FALSE(error["message"].get<std::string>().empty()) << name;
    EXPECT_THAT(error["message"].get<std::string>(), Not(HasSubstr("$$$"))) << name;
    for (const auto& [hostile_name, hostile_bytes, expected] : hostile) {
      if (hostile_name == name) {
        EXPECT_THAT(error["message"].get<std::string>(), HasSubstr(expected)) << name;
      }
    }
  }
  EXPECT_EQ(ModelCount(), 1);
  CommandResult bad_axis = server_->Ctl(
      {"model", "add", Write("ok2.ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.2, 0.1, 0.1}))),
       "--up", "sideways"});
  EXPECT_EQ(bad_axis.exit_code, 1);
  EXPECT_THAT(bad_axis.err, HasSubstr("INVALID_ARGUMENT"));
  CommandResult bad_name = server_->Ctl(
      {"model", "add", Write("ok3.ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.3, 0.1, 0.1}))),
       "--name", "has space"});
  EXPECT_THAT(bad_name.err, HasSubstr("INVALID_ARGUMENT"));
  EXPECT_EQ(ModelCount(), 1);
}

TEST_F(AdminCliTest, UnitsAndUpAxisAreStored) {
  // A 100 x 50 x 20 box in millimetres, modelled with +Y up.
  const std::string obj = Write("mm_box.ply", WritePlyBinary(MakeBox({0, 0, 0}, {100, 20, 50})));
  json m = Json(server_->Ctl({"--json", "model", "add", obj, "--units", "mm", "--up", "+Y"}));
  EXPECT_DOUBLE_EQ(m["scale_to_m"].get<double>(), 0.001);
  EXPECT_EQ(m["up_axis"], "+Y");
  EXPECT_NEAR(m["bbox_max"][0].get<double>(), 0.1, 1e-9);
  EXPECT_NEAR(m["mass"]["volume_m3"].get<double>(), 1e-4, 1e-10);
}

TEST_F(AdminCliTest, LargeMeshesUploadInChunksBeyondFourMebibytes) {
  const std::string bytes = WritePlyBinary(MakeIcosphere(0.1, 7));  // 327,680 faces
  ASSERT_GT(bytes.size(), 5u << 20);
  json m = Json(server_->Ctl({"--json", "model", "add", Write("big_ball.ply", bytes)}));
  EXPECT_EQ(m["face_count"], 327680);
  EXPECT_EQ(m["mesh_bytes"], bytes.size());
  EXPECT_GT(m["stable_poses"].size(), 1000u);
}

TEST_F(AdminCliTest, FolderAndManifestRegisterManyModels) {
  Write("set/boxes/a.ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.2, 0.3})));
  Write("set/cans/b.ply", WritePlyBinary(MakeCylinder(0.02, 0.1, 16)));
  Write("set/cans/broken.obj", "v 0 0 0\n");
  CommandResult folder = server_->Ctl({"--json", "model", "add", dir_ + "/set"});
  EXPECT_EQ(folder.exit_code, 1);  // one file failed; the others are in
  json batch = json::parse(folder.out);
  EXPECT_EQ(batch["added"], 2);
  EXPECT_EQ(batch["failed"], 1);
  EXPECT_THAT(folder.err, HasSubstr("[3/3]"));
  json shown = Json(server_->Ctl({"--json", "model", "show", "a"}));
  EXPECT_EQ(shown["category"], "boxes");

  Write("m/c.ply", WritePlyBinary(MakeBox({0, 0, 0}, {10, 20, 30})));
  const std::string manifest =
      Write("m/manifest.csv", "file,category,scale_to_m,up_axis\nc.ply,crate,0.01,+Y\n");
  CommandResult from_manifest = server_->Ctl({"--json", "model", "add", manifest});
  EXPECT_EQ(from_manifest.exit_code, 0) << from_manifest.err;
  json c = Json(server_->Ctl({"--json", "model", "show", "c"}));
  EXPECT_EQ(c["category"], "crate");
  EXPECT_EQ(c["up_axis"], "+Y");
  EXPECT_NEAR(c["bbox_max"][2].get<double>(), 0.3, 1e-9);
  EXPECT_EQ(ModelCount(), 3);
}

TEST_F(AdminCliTest, RenderWritesAPictureOfTheRestingPose) {
  ASSERT_EQ(server_
                ->Ctl({"model", "add",
                       Write("tower.ply", WritePlyBinary(MakeBox({0, 0, 0}, {0.1, 0.1, 0.4})))})
                .exit_code,
            0);
  const std::string out = dir_ + "/tower.png";
  CommandResult r = server_->Ctl({"model", "render", "tower", "--pose", "2", "--out", out,
                                  "--width", "320", "--height", "240"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  cv::Mat image = cv::imread(out);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 320);
  EXPECT_EQ(image.rows, 240);
  CommandResult bad = server_->Ctl({"model", "render", "tower", "--pose", "6", "--out", out});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.err, HasSubstr("INVALID_ARGUMENT"));
  EXPECT_THAT(bad.err, HasSubstr("0..5"));
}

TEST_F(AdminCliTest, EverythingSurvivesARestart) {
  ASSERT_EQ(
      server_
          ->Ctl({"model", "add", Write("keep.ply", WritePlyBinary(MakeCylinder(0.05, 0.05, 32)))})
          .exit_code,
      0);
  const json before = Json(server_->Ctl({"--json", "model", "show", "keep"}));
  const std::string db = server_->db_path();
  server_->Stop();
  ServerProcess again(db, {"--no-demo-models"});
  ASSERT_TRUE(again.Start());
  CommandResult r = again.Ctl({"--json", "model", "show", "keep"});
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(json::parse(r.out), before);
}

TEST(DemoModelsTest, ANewDatabaseGetsTheDemoModelsOnce) {
  ServerProcess server;
  ASSERT_TRUE(server.Start());
  CommandResult list = server.Ctl({"--json", "model", "list"});
  ASSERT_EQ(list.exit_code, 0);
  std::vector<std::string> names;
  const json listed = json::parse(list.out);
  for (const json& m : listed["models"]) names.push_back(m["name"]);
  EXPECT_THAT(names, ::testing::UnorderedElementsAre("ball", "bottle", "bowl", "box", "can",
                                                     "chair", "mug", "stool", "table", "hammer",
                                                     "knife", "spoon", "spatula"));
  ASSERT_EQ(server.Ctl({"model", "rm", "chair"}).exit_code, 0);
  server.Stop();
  ServerProcess again(server.db_path());
  ASSERT_TRUE(again.Start());
  EXPECT_EQ(json::parse(again.Ctl({"--json", "model", "list"}).out)["models"].size(), 12u);
}

TEST(GrpcSurfaceTest, HealthIsServingAndMalformedCallsSayWhatIsExpected) {
  ServerProcess server("", {"--no-demo-models"});
  ASSERT_TRUE(server.Start());
  auto channel = grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());

  auto health = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext health_context;
  grpc::health::v1::HealthCheckRequest health_request;
  grpc::health::v1::HealthCheckResponse health_response;
  ASSERT_TRUE(health->Check(&health_context, health_request, &health_response).ok());
  EXPECT_EQ(health_response.status(), grpc::health::v1::HealthCheckResponse::SERVING);

  auto perception = affordance::v1::Perception::NewStub(channel);
  grpc::ClientContext context;
  affordance::v1::RenderLabelsRequest request;
  affordance::v1::RenderLabelsResponse response;
  const grpc::Status status = perception->RenderLabels(&context, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("camera intrinsics need fx_px > 0"));
  grpc::ClientContext refine_context;
  affordance::v1::RefinePoseRequest refine;
  affordance::v1::RefinePoseResponse refined;
  const grpc::Status no_frame = perception->RefinePose(&refine_context, refine, &refined);
  EXPECT_EQ(no_frame.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(no_frame.error_message(), HasSubstr("needs a depth frame"));
  grpc::ClientContext annotate_context;
  auto annotate = perception->AnnotateSequence(&annotate_context);
  affordance::v1::AnnotateFrameRequest frame_only;
  frame_only.set_frame_id(1);
  annotate->Write(frame_only);
  annotate->WritesDone();
  affordance::v1::AnnotateFrameResponse annotated;
  EXPECT_FALSE(annotate->Read(&annotated));
  const grpc::Status no_setup = annotate->Finish();
  EXPECT_EQ(no_setup.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(no_setup.error_message(), HasSubstr("setup"));
  // Recognize is built: a request without a frame says what it expects.
  grpc::ClientContext recognize_context;
  affordance::v1::RecognizeRequest recognize;
  affordance::v1::RecognizeResponse recognized;
  const grpc::Status refused = perception->Recognize(&recognize_context, recognize, &recognized);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(refused.error_message(), HasSubstr("no frame"));

  // A stream that never sends a header is refused with a message saying what is expected.
  auto admin = affordance::v1::ModelAdmin::NewStub(channel);
  grpc::ClientContext add_context;
  affordance::v1::AddModelResponse add_response;
  auto writer = admin->AddModel(&add_context, &add_response);
  affordance::v1::AddModelRequest chunk;
  chunk.set_chunk("abc");
  writer->Write(chunk);
  writer->WritesDone();
  const grpc::Status add_status = writer->Finish();
  EXPECT_EQ(add_status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(add_status.error_message(), HasSubstr("header"));
}

}  // namespace
}  // namespace afford
