// affordctl's learning commands: labels (by rule, per pose, interactively, from a file),
// training jobs, and classifier versions.

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "client/affordctl_common.h"

namespace afford::ctl {
namespace {

namespace fs = std::filesystem;
using afford::client::StatusCodeName;

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

// The affordance table of a labelled model, or its JSON.
int PrintLabelled(const Cli& cli, const pb::Model& model) {
  if (cli.json_output) {
    std::cout << ModelJson(model).dump(2) << "\n";
  } else if (!cli.quiet) {
    PrintModelText(model);
  }
  return 0;
}

// ---- interactive labelling ----------------------------------------------------------------

// Half-block truecolour picture of a PNG, `columns` wide, for a terminal.
void PrintPicture(const std::string& png, int columns) {
  const cv::Mat image =
      cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data())),
                   cv::IMREAD_COLOR);
  if (image.empty()) return;
  const int rows = std::max(2, image.rows * columns / image.cols / 2 * 2);
  cv::Mat small;
  cv::resize(image, small, cv::Size(columns, rows), 0, 0, cv::INTER_AREA);
  for (int y = 0; y + 1 < small.rows; y += 2) {
    for (int x = 0; x < small.cols; ++x) {
      const cv::Vec3b top = small.at<cv::Vec3b>(y, x), bottom = small.at<cv::Vec3b>(y + 1, x);
      std::printf("\x1b[38;2;%d;%d;%dm\x1b[48;2;%d;%d;%dm\xe2\x96\x80", top[2], top[1], top[0],
                  bottom[2], bottom[1], bottom[0]);
    }
    std::printf("\x1b[0m\n");
  }
}

bool Ask(const std::string& question, std::string& answer) {
  std::printf("%s", question.c_str());
  std::fflush(stdout);
  if (!std::getline(std::cin, answer)) return false;
  answer.erase(std::remove(answer.begin(), answer.end(), '\r'), answer.end());
  return true;
}

// The poses an operator is asked about: the most probable ones covering 95% of the drop
// probability, at most 12 (as training uses), unless --all-poses.
std::vector<int> PosesToWalk(const pb::Model& model, bool all) {
  std::vector<int> order(model.stable_poses_size());
  std::iota(order.begin(), order.end(), 0);
  if (all) return order;
  std::vector<int> out;
  double covered = 0;
  for (int i : order) {  // poses come by decreasing probability
    if (!out.empty() && (covered >= 0.95 || out.size() >= 12)) break;
    out.push_back(i);
    covered += model.stable_poses(i).probability();
  }
  return out;
}

int Interactive(Cli& cli, const std::string& name) {
  pb::Model model;
  grpc::Status status = cli.client->GetModel(name, &model);
  if (!status.ok()) return Fail(cli, "label", status);
  const bool tty = ::isatty(STDOUT_FILENO);
  const fs::path pictures =
      cli.args.Get("pictures", (fs::temp_directory_path() / ("affordctl-label-" + name)).string());
  std::error_code ec;
  fs::create_directories(pictures, ec);
  const std::vector<int> poses = PosesToWalk(model, cli.args.Has("all-poses"));
  std::printf("Labelling %s (%s): %d stable poses, asking about %zu of them. Pictures: %s\n",
              name.c_str(), model.summary().category().c_str(), model.stable_poses_size(),
              poses.size(), pictures.c_str());
  std::printf(
      "Affordances: 1 rollable, 2 containment, 3 liquid-containment, 4 unstable, "
      "5 stackable-onto, 6 sittable\n");
  std::string answer;
  if (!Ask("Which affordances does it have? (names or numbers, comma-separated; empty: none) ",
           answer)) {
    return Usage("input ended before labelling finished; nothing was changed");
  }
  std::vector<pb::Affordance> has;
  for (const std::string& word : SplitComma(answer)) {
    pb::Affordance a = AffordanceFromName(word);
    int64_t number = 0;
    if (a == pb::AFFORDANCE_UNSPECIFIED && ParseInt64(word, number) && number >= 1 && number <= 6) {
      a = static_cast<pb::Affordance>(number);
    }
    if (a == pb::AFFORDANCE_UNSPECIFIED) return Usage("'" + word + "' is no affordance");
    if (std::find(has.begin(), has.end(), a) == has.end()) has.push_back(a);
  }
  pb::LabelModelRequest request;
  request.set_name(name);
  std::vector<pb::Affordance> per_pose;
  for (int ai = 1; ai <= 6; ++ai) {
    const auto a = static_cast<pb::Affordance>(ai);
    pb::AffordanceLabel* label = request.add_labels();
    label->set_affordance(a);
    const bool listed = std::find(has.begin(), has.end(), a) != has.end();
    if (a == pb::UNSTABLE) {
      if (!Ask("unstable: decide from geometry (tipping angle below 15 deg)? [Y/n] ", answer)) {
        return Usage("input ended before labelling finished; nothing was changed");
      }
      if (answer != "n" && answer != "N") {
        label->mutable_rules()->add_rules("computed");
        continue;
      }
    }
    if (!listed) {
      label->mutable_rules()->add_rules("never");
      continue;
    }
    if (!Ask(AffordanceName(a) + ": usable in every stable pose (never hidden)? [y/N] ", answer)) {
      return Usage("input ended before labelling finished; nothing was changed");
    }
    if (answer == "y" || answer == "Y") {
      label->mutable_rules()->add_rules("any");
      continue;
    }
    label->mutable_per_pose();
    per_pose.push_back(a);
  }
  for (int pose : poses) {
    if (per_pose.empty()) break;
    pb::RenderModelRequest render;
    render.set_name(name);
    render.set_pose_index(pose);
    render.set_width_px(480);
    render.set_height_px(360);
    std::string png;
    status = cli.client->RenderModel(render, &png);
    if (!status.ok()) return Fail(cli, "render", status);
    const fs::path file = pictures / ("pose_" + std::to_string(pose) + ".png");
    std::ofstream(file, std::ios::binary)
        .write(png.data(), static_cast<std::streamsize>(png.size()));
    const pb::StablePose& p = model.stable_poses(pose);
    std::printf("\nPose %d: up (%.3f, %.3f, %.3f), probability %.3f — %s\n", pose, p.up().x(),
                p.up().y(), p.up().z(), p.probability(), file.c_str());
    if (tty) PrintPicture(png, 64);
    for (pb::Affordance a : per_pose) {
      if (!Ask("  " + AffordanceName(a) + " available here? [y/n/?] ", answer)) {
        return Usage("input ended before labelling finished; nothing was changed");
      }
      if (answer != "y" && answer != "n" && answer != "?") {
        return Usage("answer y, n or ?; got '" + answer + "'; nothing was changed");
      }
      for (pb::AffordanceLabel& label : *request.mutable_labels()) {
        if (label.affordance() != a) continue;
        pb::PoseLabel* pl = label.mutable_per_pose()->add_poses();
        pl->set_pose_index(pose);
        pl->set_available(answer == "y");
        pl->set_uncertain(answer == "?");
      }
    }
  }
  pb::LabelModelResponse response;
  status = cli.client->LabelModel(request, &response);
  if (!status.ok()) return Fail(cli, "label", status);
  return PrintLabelled(cli, response.model());
}

}  // namespace

int Label(Cli& cli) {
  const auto& p = cli.args.positional;
  if (p.size() >= 2 && p[1] == "import") return LabelImport(cli);
  if (p.size() < 2) return Usage("label needs NAME");
  const std::string name = p[1];
  if (cli.args.Has("interactive")) return Interactive(cli, name);
  if (p.size() < 3) return Usage("label needs NAME AFFORDANCE (and RULES, --poses or --clear)");
  const pb::Affordance affordance = AffordanceFromName(p[2]);
  if (affordance == pb::AFFORDANCE_UNSPECIFIED) {
    return Usage("unknown affordance '" + p[2] +
                 "'; expected rollable, containment, liquid-containment, unstable, "
                 "stackable-onto, sittable");
  }
  pb::LabelModelRequest request;
  request.set_name(name);
  pb::AffordanceLabel* label = request.add_labels();
  label->set_affordance(affordance);
  if (cli.args.Has("clear")) {
    label->set_clear(true);
  } else if (cli.args.Has("poses")) {
    for (const std::string& item : SplitComma(cli.args.Get("poses"))) {
      const size_t eq = item.find('=');
      int64_t index = 0;
      const std::string value = eq == std::string::npos ? "" : item.substr(eq + 1);
      if (eq == std::string::npos || !ParseInt64(item.substr(0, eq), index) ||
          (value != "1" && value != "0" && value != "?" && value != ".")) {
        return Usage("--poses takes INDEX=1|0|?|. items, comma-separated; got '" + item + "'");
      }
      pb::PoseLabel* pose = label->mutable_per_pose()->add_poses();
      pose->set_pose_index(static_cast<int32_t>(index));
      pose->set_available(value == "1");
      pose->set_uncertain(value == "?");
      pose->set_clear(value == ".");
    }
  } else {
    if (p.size() < 4) return Usage("label needs RULES (e.g. upright or side,upside_down)");
    pb::LabelRules* rules = label->mutable_rules();
    for (const std::string& r : SplitComma(p[3])) rules->add_rules(r);
    if (cli.args.Has("tolerance")) {
      try {
        rules->set_tolerance_deg(std::stod(cli.args.Get("tolerance")));
      } catch (const std::exception&) {
        return Usage("--tolerance needs a number of degrees");
      }
    }
    rules->set_up_axis(cli.args.Get("up"));
  }
  pb::LabelModelResponse response;
  grpc::Status status = cli.client->LabelModel(request, &response);
  if (!status.ok()) return Fail(cli, "label " + name, status);
  return PrintLabelled(cli, response.model());
}

int LabelImport(Cli& cli) {
  const auto& p = cli.args.positional;
  if (p.size() < 3) return Usage("label import needs FILE");
  std::ifstream in(p[2]);
  if (!in) return Usage("cannot read '" + p[2] + "'");
  const json file = json::parse(in, nullptr, false);
  if (file.is_discarded() || !file.contains("models") || !file["models"].is_object()) {
    return Usage("'" + p[2] + "' is not a label file: expected JSON with a \"models\" object");
  }
  const double tolerance = file.value("tolerance_deg", 25.0);
  json labelled = json::array(), skipped = json::array(), failed = json::array();
  const json& models = file["models"];
  size_t index = 0;
  for (const auto& [key, entry] : models.items()) {
    ++index;
    const std::string name = fs::path(key).stem().string();
    pb::LabelModelRequest request;
    request.set_name(name);
    std::string error;
    if (!entry.contains("affordances") || !entry["affordances"].is_object()) {
      error = "entry has no \"affordances\" object";
    } else {
      for (const auto& [affordance, rule] : entry["affordances"].items()) {
        const pb::Affordance a = AffordanceFromName(affordance);
        if (a == pb::AFFORDANCE_UNSPECIFIED) {
          error = "unknown affordance '" + affordance + "'";
          break;
        }
        pb::AffordanceLabel* label = request.add_labels();
        label->set_affordance(a);
        pb::LabelRules* rules = label->mutable_rules();
        rules->set_tolerance_deg(tolerance);
        rules->set_up_axis(entry.value("up_axis", ""));
        if (rule.is_string()) {
          rules->add_rules(rule.get<std::string>());
        } else if (rule.is_array()) {
          for (const json& r : rule) rules->add_rules(r.is_string() ? r.get<std::string>() : "?");
        } else {
          error = "rule of " + affordance + " is neither a string nor a list";
          break;
        }
      }
    }
    if (!error.empty()) {
      failed.push_back({{"entry", key}, {"model", name}, {"error", error}});
      std::fprintf(stderr, "[%zu/%zu] %s: failed: %s\n", index, models.size(), key.c_str(),
                   error.c_str());
      continue;
    }
    pb::LabelModelResponse response;
    const grpc::Status status = cli.client->LabelModel(request, &response);
    if (status.error_code() == grpc::StatusCode::NOT_FOUND) {
      skipped.push_back({{"entry", key}, {"model", name}, {"reason", "no model named " + name}});
      if (!cli.quiet) {
        std::fprintf(stderr, "[%zu/%zu] %s: skipped, no model named %s\n", index, models.size(),
                     key.c_str(), name.c_str());
      }
    } else if (!status.ok()) {
      failed.push_back({{"entry", key}, {"model", name}, {"error", ErrorJson(status)}});
      std::fprintf(stderr, "[%zu/%zu] %s: failed: %s: %s\n", index, models.size(), key.c_str(),
                   StatusCodeName(status.error_code()).c_str(), status.error_message().c_str());
    } else {
      labelled.push_back(name);
      if (!cli.quiet) {
        std::fprintf(stderr, "[%zu/%zu] %s: labelled %d affordances\n", index, models.size(),
                     name.c_str(), request.labels_size());
      }
    }
  }
  if (cli.json_output) {
    std::cout << json{{"labelled", labelled}, {"skipped", skipped}, {"failed", failed}}.dump(2)
              << "\n";
  } else if (!cli.quiet) {
    std::fprintf(stderr, "%zu labelled, %zu skipped (no such model), %zu failed\n", labelled.size(),
                 skipped.size(), failed.size());
  }
  return failed.empty() ? 0 : 1;
}

int Train(Cli& cli) {
  pb::RetrainRequest request;
  try {
    request.set_folds(std::stoi(cli.args.Get("folds", "0")));
    request.set_seed(std::stoll(cli.args.Get("seed", "0")));
    request.set_pose_coverage(std::stod(cli.args.Get("pose-coverage", "0")));
    request.set_max_poses_per_model(std::stoi(cli.args.Get("max-poses", "0")));
    request.set_procedural_per_family(std::stoi(cli.args.Get("procedural", "0")));
  } catch (const std::exception&) {
    return Usage("--folds, --seed, --pose-coverage, --max-poses and --procedural need numbers");
  }
  for (const std::string& d : SplitComma(cli.args.Get("descriptors"))) request.add_descriptors(d);
  for (const std::string& c : SplitComma(cli.args.Get("classifiers"))) request.add_classifiers(c);
  request.set_no_combined_descriptor(cli.args.Has("no-combined"));
  pb::Job job;
  grpc::Status status = cli.client->Retrain(request, &job);
  if (!status.ok()) return Fail(cli, "train", status);
  if (!cli.args.Has("wait")) {
    if (cli.json_output) {
      std::cout << JobJson(job).dump(2) << "\n";
    } else if (!cli.quiet) {
      std::fprintf(stderr, "job %lld queued; follow it with `affordctl jobs %lld`\n",
                   static_cast<long long>(job.id()), static_cast<long long>(job.id()));
    }
    return 0;
  }
  const bool tty = ::isatty(STDERR_FILENO);
  int last_decile = -1;
  status = cli.client->WaitForJob(job.id(), &job, [&](const pb::Job& j) {
    if (cli.quiet) return;
    const int percent = static_cast<int>(100 * j.progress());
    if (tty) {
      const int width = 30, filled = percent * width / 100;
      std::fprintf(stderr, "\rtrain job %lld [%s%s] %3d%% %-48.48s", static_cast<long long>(j.id()),
                   std::string(filled, '#').c_str(), std::string(width - filled, ' ').c_str(),
                   percent, j.message().c_str());
    } else if (percent / 10 != last_decile) {
      last_decile = percent / 10;
      std::fprintf(stderr, "train job %lld: %3d%% %s\n", static_cast<long long>(j.id()), percent,
                   j.message().c_str());
    }
  });
  if (tty && !cli.quiet) std::fprintf(stderr, "\n");
  if (!status.ok()) return Fail(cli, "train", status);
  if (cli.json_output) {
    std::cout << JobJson(job).dump(2) << "\n";
  } else if (!cli.quiet) {
    std::fprintf(stderr, "job %lld %s: %s\n", static_cast<long long>(job.id()),
                 JobStateName(job.state()).c_str(), job.message().c_str());
  }
  return job.state() == pb::SUCCEEDED ? 0 : 1;
}

int Jobs(Cli& cli) {
  const auto& p = cli.args.positional;
  if (p.size() >= 2) {
    int64_t id = 0;
    if (!ParseInt64(p[1], id)) return Usage("jobs takes a job id; got '" + p[1] + "'");
    pb::Job job;
    grpc::Status status = cli.client->GetJob(id, &job);
    if (!status.ok()) return Fail(cli, "jobs", status);
    if (cli.json_output) {
      std::cout << JobJson(job).dump(2) << "\n";
    } else {
      std::printf(
          "job %lld (%s): %s, %.0f%%, created %s, started %s, finished %s, version %lld\n  %s\n",
          static_cast<long long>(job.id()), job.kind().c_str(), JobStateName(job.state()).c_str(),
          100 * job.progress(), job.created_at().c_str(), job.started_at().c_str(),
          job.finished_at().c_str(), static_cast<long long>(job.classifier_version()),
          job.message().c_str());
    }
    return 0;
  }
  pb::ListJobsResponse response;
  grpc::Status status = cli.client->ListJobs(&response);
  if (!status.ok()) return Fail(cli, "jobs", status);
  if (cli.json_output) {
    json jobs = json::array();
    for (const pb::Job& j : response.jobs()) jobs.push_back(JobJson(j));
    std::cout << json{{"jobs", jobs}}.dump(2) << "\n";
    return 0;
  }
  std::printf("%6s %-8s %-10s %5s %-20s %7s  %s\n", "id", "kind", "state", "done", "created",
              "version", "message");
  for (const pb::Job& j : response.jobs()) {
    std::printf("%6lld %-8s %-10s %4.0f%% %-20s %7lld  %.70s\n", static_cast<long long>(j.id()),
                j.kind().c_str(), JobStateName(j.state()).c_str(), 100 * j.progress(),
                j.created_at().c_str(), static_cast<long long>(j.classifier_version()),
                j.message().c_str());
  }
  return 0;
}

int JobCancel(Cli& cli) {
  const auto& p = cli.args.positional;
  int64_t id = 0;
  if (p.size() < 3 || !ParseInt64(p[2], id)) return Usage("job cancel needs a job id");
  pb::Job job;
  grpc::Status status = cli.client->CancelJob(id, &job);
  if (!status.ok()) return Fail(cli, "job cancel", status);
  if (cli.json_output) {
    std::cout << JobJson(job).dump(2) << "\n";
  } else if (!cli.quiet) {
    std::fprintf(stderr, "job %lld: %s\n", static_cast<long long>(id),
                 job.state() == pb::CANCELLED ? "cancelled" : "cancelling");
  }
  return 0;
}

namespace {

json VersionJson(const pb::ClassifierVersion& v) {
  json metrics = json::array();
  for (const pb::ClassifierMetric& m : v.metrics()) {
    metrics.push_back({{"affordance", AffordanceName(m.affordance())},
                       {"descriptor", m.pose_descriptor()},
                       {"classifier", m.classifier()},
                       {"params", m.params()},
                       {"cv_accuracy", m.cv_accuracy()},
                       {"cv_balanced_accuracy", m.cv_balanced_accuracy()},
                       {"examples", m.examples()},
                       {"positives", m.positives()},
                       {"selected", m.selected()}});
  }
  return {{"version", v.version()},
          {"created_at", v.created_at()},
          {"serving", v.serving()},
          {"job_id", v.job_id()},
          {"training_set_sha256", v.training_set_sha256()},
          {"model_count", v.model_count()},
          {"example_count", v.example_count()},
          {"training_seconds", v.training_seconds()},
          {"params", json::parse(v.params_json().empty() ? "{}" : v.params_json(), nullptr, false)},
          {"metrics", metrics}};
}

void PrintVersionText(const pb::ClassifierVersion& v, bool all) {
  std::printf("version %lld%s: %s, job %lld, %d models, %d poses, %.1f s, training set %.16s...\n",
              static_cast<long long>(v.version()), v.serving() ? " (serving)" : "",
              v.created_at().c_str(), static_cast<long long>(v.job_id()), v.model_count(),
              v.example_count(), v.training_seconds(), v.training_set_sha256().c_str());
  if (all) {
    std::printf("  %-19s %-9s %-6s %8s %8s %5s  %s\n", "affordance", "descr", "clf", "cv_acc",
                "cv_bal", "sel", "params");
  }
  for (const pb::ClassifierMetric& m : v.metrics()) {
    std::printf("  %-19s %-9s %-6s %8.3f %8.3f %5s  %s\n", AffordanceName(m.affordance()).c_str(),
                m.pose_descriptor().c_str(), m.classifier().c_str(), m.cv_accuracy(),
                m.cv_balanced_accuracy(), m.selected() ? "*" : "", m.params().c_str());
  }
}

}  // namespace

int Classifiers(Cli& cli) {
  const auto& p = cli.args.positional;
  const std::string what = p.size() >= 2 ? p[1] : "list";
  if (what == "list") {
    pb::ListClassifierVersionsResponse response;
    grpc::Status status = cli.client->ListClassifierVersions(&response);
    if (!status.ok()) return Fail(cli, "classifiers list", status);
    if (cli.json_output) {
      json versions = json::array();
      for (const auto& v : response.versions()) versions.push_back(VersionJson(v));
      std::cout << json{{"versions", versions}}.dump(2) << "\n";
    } else {
      for (const auto& v : response.versions()) PrintVersionText(v, false);
    }
    return 0;
  }
  int64_t version = 0;
  if ((what != "show" && what != "rollback") || p.size() < 3 || !ParseInt64(p[2], version)) {
    return Usage("classifiers takes list, show VERSION or rollback VERSION");
  }
  pb::ClassifierVersion v;
  grpc::Status status = what == "show" ? cli.client->GetClassifierVersion(version, &v)
                                       : cli.client->RollbackClassifiers(version, &v);
  if (!status.ok()) return Fail(cli, "classifiers " + what, status);
  if (cli.json_output) {
    std::cout << VersionJson(v).dump(2) << "\n";
  } else {
    PrintVersionText(v, what == "show");
  }
  return 0;
}

}  // namespace afford::ctl
