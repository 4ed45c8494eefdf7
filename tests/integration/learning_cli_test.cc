// Affordance learning through the real affordd and affordctl: labels, import, retraining in
// the background, versions, rollback, prediction for new models, bad input.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "affordance/v1/affordance.grpc.pb.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "sim/demo_models.h"
#include "tests/testing/server_process.h"
#include "tests/testing/time_scale.h"

namespace afford {
namespace {

using ::afford::testing::CommandResult;
using ::afford::testing::DeadlineIn;
using ::afford::testing::ServerProcess;
using nlohmann::json;
using ::testing::HasSubstr;
namespace fs = std::filesystem;
namespace pb = ::affordance::v1;

const std::string kDemoLabels = std::string(AFFORD_SOURCE_DIR) + "/deploy/demo_labels.json";
// Few candidates: the tests check the service, bench/affordance_eval the learning.
const std::vector<std::string> kQuickTrain = {"--descriptors", "nds3,geom", "--classifiers",
                                              "svm,rf", "--no-combined"};
// The paper's full candidate set: a job of several seconds, long enough to act on while it runs.
std::vector<std::string> FullTrain() {
  return {"--json",        "train",
          "--descriptors", "see,nds3,nds5,shot,spin,pfh,geom,evidence",
          "--classifiers", "svm,boost,rf"};
}

class LearningCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = afford::testing::MakeTempDir("afford_learning_");
    // With the demo models; no recognition views (they would compete with training for CPU).
    server_ = std::make_unique<ServerProcess>("", std::vector<std::string>{"--view-threads", "0"});
    ASSERT_TRUE(server_->Start()) << "affordd did not start";
  }
  void TearDown() override {
    server_.reset();
    fs::remove_all(dir_);
  }

  json Json(const CommandResult& r) {
    EXPECT_EQ(r.exit_code, 0) << r.err << r.out;
    return json::parse(r.out, nullptr, false);
  }
  json Show(const std::string& name) {
    return Json(server_->Ctl({"--json", "model", "show", name}));
  }

  // The index of the pose whose up vector is closest to `up` (model frame).
  static int PoseNear(const json& model, double x, double y, double z) {
    int best = -1;
    double best_dot = -2;
    for (const json& p : model["stable_poses"]) {
      const double d = p["up"][0].get<double>() * x + p["up"][1].get<double>() * y +
                       p["up"][2].get<double>() * z;
      if (d > best_dot) {
        best_dot = d;
        best = p["index"];
      }
    }
    return best;
  }

  CommandResult Train(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"--json", "train", "--wait"};
    args.insert(args.end(), kQuickTrain.begin(), kQuickTrain.end());
    args.insert(args.end(), extra.begin(), extra.end());
    return server_->Ctl(args);
  }

  std::unique_ptr<pb::ModelAdmin::Stub> Admin() {
    return pb::ModelAdmin::NewStub(
        grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials()));
  }

  std::string dir_;
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(LearningCliTest, RuleLabelsMarkPosesAvailableOrHidden) {
  const json labelled =
      Json(server_->Ctl({"--json", "label", "mug", "containment", "upright", "--tolerance", "20"}));
  const int upright = PoseNear(labelled, 0, 0, 1);
  const int upside_down = PoseNear(labelled, 0, 0, -1);
  ASSERT_NE(upright, upside_down);
  const json mug = Show("mug");
  EXPECT_EQ(mug["labels"]["containment"]["rules"], json::array({"upright"}));
  EXPECT_EQ(mug["labels"]["containment"]["tolerance_deg"], 20.0);
  for (const json& pose : mug["stable_poses"]) {
    const json& c = pose["affordances"]["containment"];
    EXPECT_EQ(c["state"], pose["index"] == upright ? "available" : "hidden") << pose["index"];
    EXPECT_EQ(c["source"], "label");
    EXPECT_EQ(c["confidence"], 1.0);
    // Nothing trained and nothing labelled: the computed evidence answers (a mug is no seat).
    EXPECT_EQ(pose["affordances"]["sittable"]["state"], "absent");
    EXPECT_EQ(pose["affordances"]["sittable"]["source"], "computed");
    EXPECT_GT(pose["affordances"]["sittable"]["confidence"].get<double>(), 0.99);
    // Unstable always has the geometric answer.
    EXPECT_EQ(pose["affordances"]["unstable"]["source"], "computed");
    EXPECT_EQ(pose["affordances"]["unstable"]["state"],
              pose["affordances"]["unstable"]["computed_state"]);
  }
  // "never" makes it absent everywhere.
  Json(server_->Ctl({"--json", "label", "mug", "sittable", "never"}));
  const json never = Show("mug");  // kept: a range-for over a temporary's member reads freed memory
  for (const json& pose : never["stable_poses"]) {
    EXPECT_EQ(pose["affordances"]["sittable"]["state"], "absent");
  }
}

TEST_F(LearningCliTest, PerPoseLabelsMergeAndClear) {
  Json(server_->Ctl({"--json", "label", "can", "rollable", "--poses", "1=1,2=?"}));
  Json(server_->Ctl({"--json", "label", "can", "rollable", "--poses", "0=0"}));
  json can = Show("can");
  EXPECT_EQ(can["labels"]["rollable"]["per_pose"].get<std::string>().substr(0, 3), "01?");
  EXPECT_EQ(can["stable_poses"][0]["affordances"]["rollable"]["state"], "hidden");
  EXPECT_EQ(can["stable_poses"][1]["affordances"]["rollable"]["state"], "available");
  // Uncertain and untrained: the computed evidence answers.
  EXPECT_EQ(can["stable_poses"][2]["affordances"]["rollable"]["source"], "computed");
  // One pose's label cleared, the others kept; the last one cleared leaves no label.
  Json(server_->Ctl({"--json", "label", "can", "rollable", "--poses", "1=."}));
  EXPECT_EQ(Show("can")["labels"]["rollable"]["per_pose"].get<std::string>().substr(0, 3), "0.?");
  Json(server_->Ctl({"--json", "label", "can", "rollable", "--poses", "0=.,2=."}));
  EXPECT_FALSE(Show("can")["labels"].contains("rollable"));
  Json(server_->Ctl({"--json", "label", "can", "rollable", "--poses", "0=0"}));
  Json(server_->Ctl({"--json", "label", "can", "rollable", "--clear"}));
  can = Show("can");
  EXPECT_FALSE(can["labels"].contains("rollable"));
  // The demo can (axis +Z) rolls on its side and nowhere else.
  for (const json& pose : can["stable_poses"]) {
    const json& rollable = pose["affordances"]["rollable"];
    const bool lying = std::abs(pose["up"][2].get<double>()) < 0.2;
    EXPECT_EQ(rollable["source"], "computed");
    EXPECT_EQ(rollable["state"], lying ? "available" : "hidden") << pose["index"];
  }
}

TEST_F(LearningCliTest, BadLabelsAreRejectedAndChangeNothing) {
  CommandResult r = server_->Ctl({"--json", "label", "no-such-model", "rollable", "side"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "NOT_FOUND");

  r = server_->Ctl({"--json", "label", "mug", "containment", "sideways"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "INVALID_ARGUMENT");
  EXPECT_THAT(r.err, HasSubstr("unknown label rule 'sideways'"));

  r = server_->Ctl({"--json", "label", "mug", "containment", "computed"});
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "INVALID_ARGUMENT");

  r = server_->Ctl({"--json", "label", "mug", "containment", "--poses", "0=1,999=0"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "INVALID_ARGUMENT");
  EXPECT_THAT(r.err, HasSubstr("pose index 999 is out of range"));

  r = server_->Ctl({"label", "mug", "graspable", "any"});
  EXPECT_EQ(r.exit_code, 2);  // refused by the CLI before any call
  EXPECT_THAT(r.err, HasSubstr("unknown affordance 'graspable'"));

  // Through the API: an affordance enum the server does not know, in a request that also
  // carries a valid label; the valid one must not be stored either.
  pb::LabelModelRequest request;
  request.set_name("mug");
  pb::AffordanceLabel* good = request.add_labels();
  good->set_affordance(pb::ROLLABLE);
  good->mutable_rules()->add_rules("side");
  pb::AffordanceLabel* bad = request.add_labels();
  bad->set_affordance(static_cast<pb::Affordance>(42));
  bad->mutable_rules()->add_rules("any");
  pb::LabelModelResponse response;
  grpc::ClientContext context;
  const grpc::Status status = Admin()->LabelModel(&context, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("affordance 42"));

  EXPECT_TRUE(Show("mug")["labels"].empty());
}

TEST_F(LearningCliTest, ImportTrainPredictVersionsAndRollback) {
  json imported = Json(server_->Ctl({"--json", "label", "import", kDemoLabels}));
  EXPECT_EQ(imported["labelled"].size(), 9u);
  EXPECT_TRUE(imported["skipped"].empty());

  json job = Json(Train());
  EXPECT_EQ(job["state"], "succeeded") << job.dump();
  EXPECT_EQ(job["classifier_version"], 1);
  EXPECT_EQ(job["progress"], 1.0);

  // A model added now is predicted by version 1: a mug 10% larger than the demo mug.
  DemoModel mug = MakeDemoModels()[3];
  ASSERT_EQ(mug.name, "mug");
  for (Eigen::Vector3d& v : mug.mesh.vertices) v *= 1.1;
  const std::string file = dir_ + "/big_mug.ply";
  std::ofstream(file, std::ios::binary) << WritePlyBinary(mug.mesh);
  Json(server_->Ctl({"--json", "model", "add", file}));
  json big = Show("big_mug");
  EXPECT_EQ(big["classifier_version"], 1);
  EXPECT_TRUE(big["labels"].empty());
  for (const json& pose : big["stable_poses"]) {
    for (const char* name :
         {"rollable", "containment", "liquid-containment", "stackable-onto", "sittable"}) {
      const json& a = pose["affordances"][name];
      EXPECT_EQ(a["source"], "predicted") << name;
      EXPECT_GE(a["confidence"].get<double>(), 0.0);
      EXPECT_LE(a["confidence"].get<double>(), 1.0);
      EXPECT_EQ(a["state"], a["predicted_state"]);
    }
    EXPECT_TRUE(pose["affordances"]["unstable"].contains("predicted_state"));
  }
  const int upright = PoseNear(big, 0, 0, 1);
  EXPECT_EQ(big["stable_poses"][upright]["affordances"]["containment"]["state"], "available");
  EXPECT_EQ(big["stable_poses"][upright]["affordances"]["sittable"]["state"], "absent");

  // A second version (another seed) takes over; labelled models keep their labels' states.
  job = Json(Train({"--seed", "7"}));
  EXPECT_EQ(job["classifier_version"], 2);
  const json big_by_version_2 = Show("big_mug");
  EXPECT_EQ(big_by_version_2["classifier_version"], 2);
  json versions = Json(server_->Ctl({"--json", "classifiers", "list"}))["versions"];
  ASSERT_EQ(versions.size(), 2u);
  EXPECT_FALSE(versions[0]["serving"]);
  EXPECT_TRUE(versions[1]["serving"]);
  EXPECT_EQ(versions[1]["model_count"], 9);
  EXPECT_EQ(versions[1]["params"]["seed"], 7);
  EXPECT_EQ(versions[1]["metrics"].size(), 6u);  // the selected pair of each affordance
  const json shown = Json(server_->Ctl({"--json", "classifiers", "show", "2"}));
  EXPECT_EQ(shown["metrics"].size(), 6u * 2 * 2);  // affordances x descriptors x classifiers

  json rolled = Json(server_->Ctl({"--json", "classifiers", "rollback", "1"}));
  EXPECT_TRUE(rolled["serving"]);
  EXPECT_EQ(Show("big_mug")["classifier_version"], 1);
  EXPECT_EQ(Show("mug")["stable_poses"][0]["affordances"]["containment"]["source"], "label");

  // Version 2's answers stay readable beside the serving version's, to compare the two.
  const json compared =
      Json(server_->Ctl({"--json", "model", "show", "big_mug", "--classifier-version", "2"}));
  EXPECT_EQ(compared["classifier_version"], 2);
  EXPECT_EQ(compared["stable_poses"], big_by_version_2["stable_poses"]);
  CommandResult unknown =
      server_->Ctl({"--json", "model", "show", "big_mug", "--classifier-version", "99"});
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_EQ(json::parse(unknown.out)["error"]["code"], "NOT_FOUND");
  EXPECT_THAT(json::parse(unknown.out)["error"]["message"].get<std::string>(),
              HasSubstr("classifier version 99 has no predictions for model 'big_mug'"));

  CommandResult r = server_->Ctl({"--json", "classifiers", "rollback", "99"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "NOT_FOUND");
  EXPECT_EQ(Show("big_mug")["classifier_version"], 1);
}

TEST_F(LearningCliTest, ANewMeshGetsComputedEvidenceAndTheServedChoicePerAffordance) {
  Json(server_->Ctl({"--json", "label", "import", kDemoLabels}));
  // With the evidence among the descriptors, the evidence itself competes with the classifiers.
  const json job = Json(server_->Ctl({"--json", "train", "--wait", "--descriptors", "geom,evidence",
                                      "--classifiers", "rf", "--no-combined"}));
  ASSERT_EQ(job["state"], "succeeded") << job.dump();

  // A cup never trained on: outer radius 4 cm, 3 mm walls, 9 cm tall.
  const TriangleMesh cup =
      MakeLathe({{0, 0}, {0.04, 0}, {0.04, 0.09}, {0.037, 0.09}, {0.037, 0.003}, {0, 0.003}}, 48);
  const std::string file = dir_ + "/new_cup.ply";
  std::ofstream(file, std::ios::binary) << WritePlyBinary(cup);
  Json(server_->Ctl({"--json", "model", "add", file}));
  const json shown = Show("new_cup");
  EXPECT_EQ(shown["classifier_version"], 1);
  const int upright = PoseNear(shown, 0, 0, 1);
  for (const json& pose : shown["stable_poses"]) {
    ASSERT_TRUE(pose.contains("evidence")) << pose["index"];
    for (const char* name :
         {"rollable", "containment", "liquid-containment", "stackable-onto", "sittable"}) {
      const json& a = pose["affordances"][name];
      EXPECT_TRUE(a.contains("computed_state")) << name;
      // The served choice: a classifier (predicted) or, where training chose it, the
      // evidence itself (computed, and then no predicted answer).
      if (a["source"] == "predicted") {
        EXPECT_EQ(a["state"], a["predicted_state"]) << name;
      } else {
        EXPECT_EQ(a["source"], "computed") << name;
        EXPECT_EQ(a["state"], a["computed_state"]) << name;
        EXPECT_FALSE(a.contains("predicted_state")) << name;
      }
    }
  }
  const json& up = shown["stable_poses"][upright];
  const double inner = M_PI * 0.037 * 0.037 * 0.087;
  EXPECT_NEAR(up["evidence"]["liquid_volume_m3"].get<double>(), inner, 0.2 * inner);
  EXPECT_EQ(up["affordances"]["liquid-containment"]["computed_state"], "available");
  EXPECT_EQ(up["affordances"]["containment"]["computed_state"], "available");
  const int upside_down = PoseNear(shown, 0, 0, -1);
  EXPECT_EQ(shown["stable_poses"][upside_down]["evidence"]["liquid_volume_m3"], 0.0);
  EXPECT_EQ(shown["stable_poses"][upside_down]["affordances"]["containment"]["computed_state"],
            "hidden");
}

TEST(FillSettingsTest, BadFillParametersAreRefusedAtStart) {
  for (const std::vector<std::string>& flags :
       {std::vector<std::string>{"--fill-voxels", "4"},
        std::vector<std::string>{"--fill-small-object-mm", "-3"},
        std::vector<std::string>{"--fill-min-liquid-depth-mm", "deep"}}) {
    std::vector<std::string> argv = {afford::testing::AffordDPath(), "--listen", "127.0.0.1:0",
                                     "--db", "/nonexistent/never-opened.db"};
    argv.insert(argv.end(), flags.begin(), flags.end());
    const CommandResult r = afford::testing::RunCommand(argv, 30);
    EXPECT_NE(r.exit_code, 0) << flags[0];
    EXPECT_THAT(r.err, HasSubstr(flags[0].substr(2, 4))) << r.err;
  }
  const CommandResult r = afford::testing::RunCommand(
      {afford::testing::AffordDPath(), "--listen", "127.0.0.1:0", "--fill-voxels", "4"}, 30);
  EXPECT_THAT(r.err, HasSubstr("'fill_voxels' = 4 refused: fill option voxels_along_longest is 4; "
                               "it must be 8 to 256"));
}

TEST_F(LearningCliTest, ServingNeverWaitsOnTraining) {
  Json(server_->Ctl({"--json", "label", "import", kDemoLabels}));
  const json job = Json(server_->Ctl(FullTrain()));
  ASSERT_EQ(job["state"], "queued");
  auto admin = Admin();
  int answered_while_running = 0, calls = 0;
  pb::Job state;
  // Bounded: the job ends long before.
  const auto give_up = DeadlineIn(std::chrono::seconds(300));
  while (std::chrono::steady_clock::now() < give_up) {
    grpc::ClientContext job_context;
    pb::GetJobRequest get_job;
    get_job.set_id(job["id"]);
    ASSERT_TRUE(admin->GetJob(&job_context, get_job, &state).ok());
    if (state.state() != pb::QUEUED && state.state() != pb::RUNNING) break;
    grpc::ClientContext list_context;
    pb::ListModelsResponse list;
    ASSERT_TRUE(admin->ListModels(&list_context, pb::ListModelsRequest(), &list).ok());
    EXPECT_EQ(list.models_size(), 13);
    grpc::ClientContext get_context;
    pb::GetModelRequest get;
    get.set_name("chair");
    pb::Model model;
    ASSERT_TRUE(admin->GetModel(&get_context, get, &model).ok());
    ++calls;
    if (state.state() == pb::RUNNING) ++answered_while_running;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(state.state(), pb::SUCCEEDED) << state.message();
  EXPECT_GE(answered_while_running, 5) << "list and get answered " << calls << " times in all";
}

TEST_F(LearningCliTest, CancelledJobsLeaveServingUntouched) {
  Json(server_->Ctl({"--json", "label", "import", kDemoLabels}));
  const json first = Json(server_->Ctl(FullTrain()));
  const json second = Json(server_->Ctl(FullTrain()));
  // The second waits behind the first: cancelled at once.
  json cancelled =
      Json(server_->Ctl({"--json", "job", "cancel", std::to_string(second["id"].get<int>())}));
  EXPECT_EQ(cancelled["state"], "cancelled");
  Json(server_->Ctl({"--json", "job", "cancel", std::to_string(first["id"].get<int>())}));
  json state;
  for (int i = 0; i < 600; ++i) {
    state = Json(server_->Ctl({"--json", "jobs", std::to_string(first["id"].get<int>())}));
    if (state["state"] != "running" && state["state"] != "queued") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(state["state"], "cancelled");
  EXPECT_TRUE(Json(server_->Ctl({"--json", "classifiers", "list"}))["versions"].empty());
  EXPECT_EQ(Show("mug")["classifier_version"], 0);
  // Cancelling an ended job is refused.
  CommandResult r =
      server_->Ctl({"--json", "job", "cancel", std::to_string(second["id"].get<int>())});
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "FAILED_PRECONDITION");
}

TEST_F(LearningCliTest, TrainingWithoutLabelsFailsAndSaysWhy) {
  CommandResult r = Train();
  EXPECT_EQ(r.exit_code, 1);
  const json job = json::parse(r.out);
  EXPECT_EQ(job["state"], "failed");
  EXPECT_THAT(job["message"].get<std::string>(), HasSubstr("no labelled models"));
  r = server_->Ctl({"--json", "train", "--classifiers", "knn"});
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "INVALID_ARGUMENT");
  r = server_->Ctl({"--json", "train", "--folds", "1"});
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "INVALID_ARGUMENT");
  r = server_->Ctl({"--json", "train", "--procedural", "99"});
  EXPECT_EQ(json::parse(r.out)["error"]["code"], "INVALID_ARGUMENT");
  EXPECT_THAT(r.err, HasSubstr("procedural_per_family must be 0 to 20; got 99"));
}

TEST_F(LearningCliTest, DefaultTrainingServesTheCandidatesEvaluatedAcrossSources) {
  Json(server_->Ctl({"--json", "label", "import", kDemoLabels}));
  const json job = Json(server_->Ctl({"--json", "train", "--wait"}));
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  const json version = Json(server_->Ctl({"--json", "classifiers", "show", "1"}));
  EXPECT_EQ(version["params"]["descriptors"], json::array({"geom", "nds3", "evidence"}));
  EXPECT_EQ(version["params"]["classifiers"], json::array({"svm", "rf"}));
  // Every candidate: 3 descriptors and their combination with 2 kinds, and the evidence itself.
  EXPECT_EQ(version["metrics"].size(), 6u * (4 * 2 + 1));
}

TEST_F(LearningCliTest, ProceduralFamiliesJoinTheTrainingSetWhenAsked) {
  Json(server_->Ctl({"--json", "label", "import", kDemoLabels}));
  const json job = Json(Train({"--procedural", "1"}));
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  const json versions = Json(server_->Ctl({"--json", "classifiers", "list"}))["versions"];
  ASSERT_EQ(versions.size(), 1u);
  EXPECT_EQ(versions[0]["params"]["procedural_per_family"], 1);
  EXPECT_EQ(versions[0]["model_count"], 9);  // the registered labelled models
  // One model of each of the 12 families, at most 12 poses each, beside the 9 models' poses.
  const int examples = versions[0]["example_count"];
  const json without = Json(Train());
  const json both = Json(server_->Ctl({"--json", "classifiers", "list"}))["versions"];
  ASSERT_EQ(both.size(), 2u);
  EXPECT_GE(examples - both[1]["example_count"].get<int>(), 12);
  EXPECT_EQ(without["state"], "succeeded");
}

TEST_F(LearningCliTest, ARestartReloadsTheServingVersionAndFailsInterruptedJobs) {
  Json(server_->Ctl({"--json", "label", "import", kDemoLabels}));
  ASSERT_EQ(Json(Train())["classifier_version"], 1);
  const json running = Json(server_->Ctl(FullTrain()));
  for (int i = 0; i < 100; ++i) {
    if (Json(server_->Ctl({"--json", "jobs", std::to_string(running["id"].get<int>())}))["state"] ==
        "running") {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const std::string db = server_->db_path();
  server_->Kill();
  ServerProcess again(db);
  ASSERT_TRUE(again.Start());
  const json job =
      json::parse(again.Ctl({"--json", "jobs", std::to_string(running["id"].get<int>())}).out);
  EXPECT_EQ(job["state"], "failed");
  EXPECT_THAT(job["message"].get<std::string>(), HasSubstr("interrupted"));
  const json mug = json::parse(again.Ctl({"--json", "model", "show", "mug"}).out);
  EXPECT_EQ(mug["classifier_version"], 1);
}

TEST_F(LearningCliTest, InteractiveLabellingWalksThePoses) {
  // The stool: sittable and stackable-onto only upright; unstable from geometry.
  const json stool = Show("stool");
  const int upright = PoseNear(stool, 0, 0, 1);
  std::string answers = "sittable,5\n\nn\nn\n";  // has; unstable computed; neither in every pose
  // Then per walked pose: sittable?, stackable-onto?
  const int walked = std::min<int>(12, stool["stable_poses"].size());
  double covered = 0;
  int asked = 0;
  for (const json& p : stool["stable_poses"]) {
    if (asked > 0 && (covered >= 0.95 || asked >= walked)) break;
    const bool up = p["index"] == upright;
    answers += up ? "y\ny\n" : "n\nn\n";
    covered += p["probability"].get<double>();
    ++asked;
  }
  const std::string pictures = dir_ + "/pictures";
  const CommandResult r = server_->Ctl(
      {"--json", "label", "stool", "--interactive", "--pictures", pictures}, 120, answers);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_TRUE(fs::exists(pictures + "/pose_0.png"));
  const json out = json::parse(r.out.substr(r.out.find("{\n")));
  EXPECT_EQ(out["labels"]["unstable"]["rules"], json::array({"computed"}));
  EXPECT_EQ(out["labels"]["rollable"]["rules"], json::array({"never"}));
  EXPECT_EQ(out["labels"]["sittable"]["per_pose"].get<std::string>()[upright], '1');
  EXPECT_EQ(out["stable_poses"][upright]["affordances"]["sittable"]["state"], "available");
  EXPECT_EQ(out["stable_poses"][upright]["affordances"]["stackable-onto"]["state"], "available");
  const int other = upright == 0 ? 1 : 0;
  EXPECT_EQ(out["stable_poses"][other]["affordances"]["sittable"]["state"], "hidden");

  // Input that ends early changes nothing.
  const CommandResult cut = server_->Ctl({"label", "chair", "--interactive"}, 60, "sittable\n");
  EXPECT_EQ(cut.exit_code, 2);
  EXPECT_TRUE(Show("chair")["labels"].empty());
}

TEST_F(LearningCliTest, ImportReportsEntriesWithoutModelsAndBadEntries) {
  const std::string file = dir_ + "/labels.json";
  std::ofstream(file) << R"({"tolerance_deg": 25, "models": {
    "furniture/mug/mug.obj": {"up_axis": "+Z", "affordances": {"containment": "upright"}},
    "x/unknown_thing.obj": {"up_axis": "+Z", "affordances": {"rollable": "any"}}}})";
  json result = Json(server_->Ctl({"--json", "label", "import", file}));
  EXPECT_EQ(result["labelled"], json::array({"mug"}));
  ASSERT_EQ(result["skipped"].size(), 1u);
  EXPECT_EQ(result["skipped"][0]["model"], "unknown_thing");

  std::ofstream(file) << R"({"models": {
    "a/bowl.ply": {"affordances": {"graspable": "any"}},
    "a/can.ply": {"affordances": {"rollable": "sideways"}}}})";
  const CommandResult bad = server_->Ctl({"--json", "label", "import", file});
  EXPECT_EQ(bad.exit_code, 1);
  result = json::parse(bad.out);
  EXPECT_EQ(result["failed"].size(), 2u);
  EXPECT_TRUE(Show("bowl")["labels"].empty());
  EXPECT_TRUE(Show("can")["labels"].empty());
}

}  // namespace
}  // namespace afford
