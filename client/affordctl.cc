// affordctl: the admin CLI of the affordance service. A client like any other: everything goes
// through the ModelAdmin API. `--json` gives machine-readable output on stdout (fields are
// documented in docs/cli.md and kept stable); messages and progress go to stderr.

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "absl/strings/str_join.h"
#include "client/affordance_client.h"
#include "client/affordctl_common.h"
#include "client/cli_args.h"
#include "client/mesh_manifest.h"
#include "core/geometry/obj_materials.h"

namespace afford::ctl {
const char kProgram[] = "affordctl";
const char kUsage[] =
    "usage: affordctl [--server HOST:PORT] [--json] [--quiet] [--deadline-s S] COMMAND ...\n"
    "  (--deadline-s: how long each call may take, default 600 s; 6 h for annotate)\n"
    "\n"
    "  model add FILE|DIR|MANIFEST.csv [--name N] [--category C] [--scale S | --units mm|cm|m|in]\n"
    "            [--up +X|-X|+Y|-Y|+Z|-Z] [--replace] [--wait [--wait-s S]] "
    "[--no-material-colours]\n"
    "            [--parts-property NAME | --parts-colours [--colour-tolerance N] | --parts-file "
    "F]\n"
    "      Registers a mesh (obj, ply, stl, off, glb, gltf). A folder registers every mesh in it\n"
    "      (name = file stem, category = parent folder); a CSV manifest has a `file` column and\n"
    "      optional `model_name`, `category`, `scale_to_m`, `up_axis` columns. --wait waits (up\n"
    "      to S seconds, default 900) until the added models' recognition views are ready.\n"
    "      An OBJ's material colours (its mtllib's Kd and map_Kd textures, beside it) are baked\n"
    "      into its vertices before upload, so frames' colour images can be checked against\n"
    "      them; --no-material-colours sends the file as it is.\n"
    "  model list [--category C]   with how many models' views are still pending\n"
    "  model show NAME [--classifier-version V]  stable poses: index, up, probability,\n"
    "      tipping angle, affordances (predicted by version V instead of the serving one)\n"
    "  model rm NAME\n"
    "  health [--service NAME]  the server's gRPC health: SERVING (exit 0) or NOT_SERVING (1)\n"
    "  model render NAME --pose K --out FILE.png [--width W] [--height H]\n"
    "  model parts NAME [--out FILE.png] [--pose K]\n"
    "      Part labels per vertex (paper 001): counts, and a picture in the label palette.\n"
    "  eval segmentation PRED_DIR GT_DIR [--tolerance N]\n"
    "      IoU per part label and mean IoU (Background counts) over label PNGs matched by name.\n"
    "  annotate first DEPTH.png --rgb COLOR.png --poses ROUGH.json|--place PLACES --out "
    "POSES.json\n"
    "          --fx F --fy F --cx C --cy C [--depth-scale S] [--no-icp]\n"
    "          [--nudge NAME:dx,dy,dz,droll,dpitch,dyaw] [--overlay OUT.png]\n"
    "      Refines rough first-frame poses by ICP on the depth (paper 001, 4.2), then the\n"
    "      optional step (metres, degrees, camera frame); the overlay shows the labels on RGB.\n"
    "      PLACES: NAME:x,y,z,roll,pitch,yaw[;NAME:...], rough poses in the camera frame.\n"
    "  annotate sequence DIR --poses FIRST.json --marker-length M --out OUT_DIR\n"
    "          --fx F --fy F --cx C --cy C [--depth-scale S] [--dictionary DICT_4X4_50]\n"
    "          [--motion joint|mean|paper] [--refine] [--refine-every-frame]\n"
    "          [--image-only-markers] [--points]\n"
    "      Follows the camera by ArUco markers and writes a label image for every frame of\n"
    "      DIR (rgb/ + depth/, or NAME-color.png + NAME-depth.png) into OUT_DIR: rgb/, depth/,\n"
    "      labels/ (palette), label_index/, poses/NAME.json, annotation.json.\n"
    "\n"
    "  label NAME AFFORDANCE RULE[,RULE...] [--tolerance DEG] [--up AXIS]\n"
    "      Labels every stable pose by a rule on its up vector: upright, upside_down, side, any,\n"
    "      never, uncertain (left out of training), computed (unstable only: tipping angle).\n"
    "  label NAME AFFORDANCE --poses 0=1,1=0,2=?,3=.   per pose: 1 available, 0 not,\n"
    "      ? uncertain, . clear that pose's label\n"
    "  label NAME AFFORDANCE --clear               back to prediction\n"
    "  label NAME --interactive [--all-poses] [--pictures DIR]\n"
    "      Walks through the model's stable poses with a picture of each (the paper's tool).\n"
    "  label import FILE        labels/affordances.json format; entries name models by file stem\n"
    "  train [--folds K] [--seed S] [--descriptors see,nds3,...,geom,evidence]\n"
    "        [--classifiers svm,boost,rf] [--no-combined] [--pose-coverage P] [--max-poses N]\n"
    "        [--procedural N] [--wait]\n"
    "      Starts a background retrain; --wait shows progress and waits for the result.\n"
    "      --procedural N adds N procedural models of each family (cups .. benches, labels by\n"
    "      construction) to the labelled ones.\n"
    "  jobs [ID]                list jobs, or show one\n"
    "  job cancel ID\n"
    "  classifiers list | show VERSION | rollback VERSION\n"
    "\n"
    "  AFFORDANCE: rollable, containment, liquid-containment, unstable, stackable-onto, "
    "sittable.\n";
}  // namespace afford::ctl

namespace {

namespace fs = std::filesystem;
using afford::client::AffordanceClient;
using afford::client::StatusCodeName;
using namespace afford::ctl;  // NOLINT: the command helpers

const std::vector<std::string> kMeshExtensions = {"obj", "ply", "stl", "off", "glb", "gltf"};

struct AddJob {
  fs::path file;
  pb::MeshHeader header;
};

void DrawProgress(const std::string& name, size_t sent, size_t total) {
  const int width = 30;
  const double share = total ? static_cast<double>(sent) / total : 1.0;
  const int filled = static_cast<int>(share * width);
  std::fprintf(stderr, "\rupload %-24.24s [%s%s] %3d%% %7.1f/%.1f MiB", name.c_str(),
               std::string(filled, '#').c_str(), std::string(width - filled, ' ').c_str(),
               static_cast<int>(100 * share), sent / 1048576.0, total / 1048576.0);
  if (sent >= total) std::fprintf(stderr, "\n");
}

bool ApplyScaleAndUp(const Cli& cli, pb::MeshHeader& header, std::string& error) {
  if (cli.args.Has("scale") && cli.args.Has("units")) {
    error = "give --scale or --units, not both";
    return false;
  }
  if (cli.args.Has("scale")) {
    try {
      header.set_scale_to_m(std::stod(cli.args.Get("scale")));
    } catch (const std::exception&) {
      error = "--scale needs a number; got '" + cli.args.Get("scale") + "'";
      return false;
    }
  }
  if (cli.args.Has("units")) {
    const std::string u = Lower(cli.args.Get("units"));
    const std::map<std::string, double> units = {
        {"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}, {"in", 0.0254}};
    if (!units.count(u)) {
      error = "--units must be mm, cm, m or in; got '" + cli.args.Get("units") + "'";
      return false;
    }
    header.set_scale_to_m(units.at(u));
  }
  if (cli.args.Has("up")) header.set_up_axis(cli.args.Get("up"));
  return ApplyPartLabelOptions(cli, header, error);
}

bool CollectAddJobs(const Cli& cli, const fs::path& target, std::vector<AddJob>& jobs,
                    std::string& error) {
  pb::MeshHeader defaults;
  if (!ApplyScaleAndUp(cli, defaults, error)) return false;
  defaults.set_replace(cli.args.Has("replace"));
  defaults.set_category(cli.args.Get("category"));
  std::error_code ec;
  if (fs::is_directory(target, ec)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::recursive_directory_iterator(target, ec)) {
      const std::string ext = ExtensionOf(entry.path());
      if (entry.is_regular_file() &&
          std::find(kMeshExtensions.begin(), kMeshExtensions.end(), ext) != kMeshExtensions.end()) {
        files.push_back(entry.path());
      }
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      AddJob job{f, defaults};
      job.header.set_name(f.stem().string());
      job.header.set_format(ExtensionOf(f));
      if (!cli.args.Has("category")) job.header.set_category(f.parent_path().filename().string());
      jobs.push_back(job);
    }
    if (jobs.empty())
      error =
          "no mesh files ("
          "obj, ply, stl, off, glb, gltf) under '" +
          target.string() + "'";
    return !jobs.empty();
  }
  if (ExtensionOf(target) == "csv") {
    std::vector<afford::client::ManifestEntry> entries;
    if (!afford::client::ReadMeshManifest(target, entries, error)) return false;
    for (const afford::client::ManifestEntry& entry : entries) {
      AddJob job{entry.file, defaults};
      job.header.set_name(entry.name);
      job.header.set_format(ExtensionOf(job.file));
      if (!entry.category.empty() && !cli.args.Has("category"))
        job.header.set_category(entry.category);
      if (entry.scale_to_m != 0 && !cli.args.Has("scale") && !cli.args.Has("units")) {
        job.header.set_scale_to_m(entry.scale_to_m);
      }
      if (!entry.up_axis.empty() && !cli.args.Has("up")) job.header.set_up_axis(entry.up_axis);
      jobs.push_back(job);
    }
    return true;
  }
  AddJob job{target, defaults};
  job.header.set_name(cli.args.Has("name") ? cli.args.Get("name") : target.stem().string());
  job.header.set_format(ExtensionOf(target));
  jobs.push_back(job);
  return true;
}

int ViewsPending(const pb::ListModelsResponse& response) {
  int pending = 0;
  for (const pb::ModelSummary& s : response.models()) pending += s.recognition_views() == "pending";
  return pending;
}

// A positive number of seconds, or nothing.
std::optional<double> ParseSeconds(const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !(value > 0)) return std::nullopt;
  return value;
}

// Waits until every model in `names` has its recognition views made ("ready", or "failed: ..."
// or "off": nothing more will come), drawing progress on a terminal. False when `wait_s` passes
// first or the server cannot be asked; `error` says which.
bool WaitForViews(Cli& cli, const std::vector<std::string>& names, double wait_s,
                  std::string& error) {
  const auto start = std::chrono::steady_clock::now();
  const bool tty = ::isatty(STDERR_FILENO) && !cli.quiet;
  std::set<std::string> waiting(names.begin(), names.end());
  size_t last_shown = names.size() + 1;
  while (true) {
    pb::ListModelsResponse response;
    const grpc::Status status = cli.client->ListModels("", &response);
    if (!status.ok()) {
      error = StatusCodeName(status.error_code()) + ": " + status.error_message();
      return false;
    }
    size_t pending = 0;
    for (const pb::ModelSummary& m : response.models()) {
      if (waiting.count(m.name()) > 0 && m.recognition_views() == "pending") ++pending;
    }
    const size_t done = names.size() - pending;
    if (tty && done != last_shown) {
      const int width = 30,
                filled = static_cast<int>(width * done / std::max<size_t>(names.size(), 1));
      std::fprintf(stderr, "\rviews  [%s%s] %zu/%zu models ready", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), done, names.size());
      last_shown = done;
    }
    if (pending == 0) {
      if (tty) std::fprintf(stderr, "\n");
      return true;
    }
    const double waited =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (waited > wait_s) {
      if (tty) std::fprintf(stderr, "\n");
      error = "views of " + std::to_string(pending) + " models still pending after " +
              std::to_string(static_cast<int>(wait_s)) + " s";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

// What baking an OBJ's material colours into its vertices did (obj_materials.h).
struct MaterialColours {
  bool baked = false;
  int vertices = 0;
  std::vector<std::string> files;
  std::string not_used;  // why they could not be used, when the OBJ has materials
};

// Bakes the material colours of the OBJ `bytes` (read from `file`) into its vertices, in place.
MaterialColours BakeMaterialColours(const fs::path& file, std::string& bytes) {
  MaterialColours result;
  const fs::path folder = file.parent_path();
  auto read_side_file = [&](const std::string& path) -> std::optional<std::string> {
    std::string content, error;
    if (!ReadFile(folder / path, content, error)) return std::nullopt;
    return content;
  };
  absl::StatusOr<std::optional<afford::BakedObjColours>> baked =
      afford::BakeObjMaterialColours(bytes, read_side_file);
  if (!baked.ok()) {
    result.not_used = std::string(baked.status().message());
  } else if (baked->has_value()) {
    result.baked = true;
    result.vertices = (*baked)->coloured_vertices;
    result.files = (*baked)->files;
    bytes = std::move((*baked)->obj);
  }
  return result;
}

int ModelAdd(Cli& cli) {
  if (cli.args.positional.size() < 3) return Usage("model add needs FILE, DIR or MANIFEST.csv");
  const fs::path target = cli.args.positional[2];
  std::vector<AddJob> jobs;
  std::string error;
  if (!CollectAddJobs(cli, target, jobs, error)) return Usage(error);
  const bool batch = jobs.size() > 1 || fs::is_directory(target) || ExtensionOf(target) == "csv";
  if (batch && cli.args.Has("name")) return Usage("--name applies to a single file only");
  const std::optional<double> wait_s =
      cli.args.Has("wait-s") ? ParseSeconds(cli.args.Get("wait-s")) : std::optional<double>(900);
  if (!wait_s) return Usage("--wait-s needs a positive number of seconds");

  json results = json::array();
  int failed = 0;
  std::vector<std::string> added;  // names, for --wait
  const bool tty = ::isatty(STDERR_FILENO);
  for (size_t i = 0; i < jobs.size(); ++i) {
    const AddJob& job = jobs[i];
    const std::string name = job.header.name();
    std::string bytes;
    grpc::Status status;
    pb::AddModelResponse response;
    const auto start = std::chrono::steady_clock::now();
    MaterialColours colours;
    if (!ReadFile(job.file, bytes, error)) {
      status = grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, error);
    } else {
      if (job.header.format() == "obj" && !cli.args.Has("no-material-colours"))
        colours = BakeMaterialColours(job.file, bytes);
      afford::client::ProgressCallback progress;
      if (tty && !cli.quiet && bytes.size() > (1u << 20)) {
        progress = [&](size_t sent, size_t total) { DrawProgress(name, sent, total); };
      }
      status = cli.client->AddModel(job.header, bytes, &response, progress);
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!status.ok()) ++failed;
    if (status.ok()) added.push_back(response.model().summary().name());
    if (!cli.quiet) {
      if (batch) std::fprintf(stderr, "[%zu/%zu] ", i + 1, jobs.size());
      if (status.ok()) {
        std::fprintf(stderr, "%s: %s (%d stable poses, %d faces, %.2f s)\n", name.c_str(),
                     response.replaced() ? "replaced" : "added",
                     response.model().stable_poses_size(), response.model().summary().face_count(),
                     seconds);
        if (colours.baked) {
          std::fprintf(stderr, "    colours of its materials baked into %d vertices (%s)\n",
                       colours.vertices, absl::StrJoin(colours.files, ", ").c_str());
        }
        if (!colours.not_used.empty()) {
          std::fprintf(stderr, "    warning: its material colours are not used: %s\n",
                       colours.not_used.c_str());
        }
        for (const std::string& w : response.model().warnings()) {
          std::fprintf(stderr, "    warning: %s\n", w.c_str());
        }
      } else {
        std::fprintf(stderr, "%s: %s: %s\n", name.c_str(),
                     StatusCodeName(status.error_code()).c_str(), status.error_message().c_str());
      }
    }
    if (cli.json_output) {
      json entry = {{"file", job.file.string()}, {"name", name}, {"ok", status.ok()}};
      if (colours.baked) {
        entry["material_colours"] = {{"baked_vertices", colours.vertices},
                                     {"files", colours.files}};
      } else if (!colours.not_used.empty()) {
        entry["material_colours"] = {{"not_used", colours.not_used}};
      }
      if (status.ok()) {
        entry["model"] = ModelJson(response.model());
        entry["replaced"] = response.replaced();
      } else {
        entry["error"] = ErrorJson(status);
      }
      results.push_back(std::move(entry));
    }
  }
  if (cli.json_output) {
    if (batch) {
      std::cout << json{{"results", results},
                        {"added", static_cast<int>(jobs.size()) - failed},
                        {"failed", failed}}
                       .dump(2)
                << "\n";
    } else if (results[0]["ok"].get<bool>()) {
      json model = results[0]["model"];
      model["replaced"] = results[0]["replaced"];
      if (results[0].contains("material_colours"))
        model["material_colours"] = results[0]["material_colours"];
      std::cout << model.dump(2) << "\n";
    } else {
      std::cout << json{{"error", results[0]["error"]}}.dump(2) << "\n";
    }
  }
  if (batch && !cli.quiet) {
    std::fprintf(stderr, "%zu registered, %d failed\n", jobs.size() - failed, failed);
  }
  if (cli.args.Has("wait") && !added.empty()) {
    if (!WaitForViews(cli, added, *wait_s, error)) {
      std::fprintf(stderr, "affordctl: model add --wait: %s\n", error.c_str());
      return 1;
    }
  }
  return failed == 0 ? 0 : 1;
}

int ModelList(Cli& cli) {
  pb::ListModelsResponse response;
  grpc::Status status = cli.client->ListModels(cli.args.Get("category"), &response);
  if (!status.ok()) return Fail(cli, "model list", status);
  if (cli.json_output) {
    json models = json::array();
    for (const pb::ModelSummary& s : response.models()) models.push_back(SummaryJson(s));
    std::cout << json{{"models", models}, {"views_pending", ViewsPending(response)}}.dump(2)
              << "\n";
    return 0;
  }
  std::printf("%-28s %-12s %8s %8s %6s  %s\n", "name", "category", "vertices", "faces", "poses",
              "views");
  for (const pb::ModelSummary& s : response.models()) {
    std::printf("%-28s %-12s %8d %8d %6d  %s\n", s.name().c_str(), s.category().c_str(),
                s.vertex_count(), s.face_count(), s.stable_pose_count(),
                s.recognition_views().c_str());
  }
  std::printf("%d models, %d with recognition views pending\n", response.models_size(),
              ViewsPending(response));
  return 0;
}

int ModelShow(Cli& cli) {
  if (cli.args.positional.size() < 3) return Usage("model show needs NAME");
  int64_t version = 0;
  if (cli.args.Has("classifier-version") &&
      (!ParseInt64(cli.args.Get("classifier-version"), version) || version <= 0)) {
    return Usage("--classifier-version needs a version number (classifiers list shows them)");
  }
  pb::Model model;
  grpc::Status status = cli.client->GetModel(cli.args.positional[2], &model, version);
  if (!status.ok()) return Fail(cli, "model show", status);
  if (cli.json_output) {
    std::cout << ModelJson(model).dump(2) << "\n";
  } else {
    PrintModelText(model);
  }
  return 0;
}

// Exit 0 when the server answers SERVING, 1 otherwise: for container and service health checks.
int Health(Cli& cli) {
  const std::string service = cli.args.Has("service") ? cli.args.Get("service") : "";
  std::string status;
  const grpc::Status answer = cli.client->Health(service, &status);
  if (!answer.ok()) return Fail(cli, "health", answer);
  // What it serves, where the server says (a health check needs no credentials; this does).
  pb::ServerStatus server;
  const bool known = cli.client->ServerStatus(&server).ok();
  if (cli.json_output) {
    json out = {{"status", status}};
    if (known) {
      out["role"] = server.role();
      out["snapshot_version"] = server.snapshot_version();
      out["writer"] = server.writer();
      out["models"] = server.models();
    }
    std::cout << out.dump(2) << "\n";
  } else if (!cli.quiet) {
    std::cout << status;
    if (known && server.role() == "replica") {
      std::cout << "  replica of " << server.writer() << ", snapshot " << server.snapshot_version()
                << ", " << server.models() << " models";
    } else if (known) {
      std::cout << "  writer, " << server.models() << " models, newest snapshot "
                << server.snapshot_version();
    }
    std::cout << "\n";
  }
  return status == "SERVING" ? 0 : 1;
}

int ModelRemove(Cli& cli) {
  if (cli.args.positional.size() < 3) return Usage("model rm needs NAME");
  const std::string name = cli.args.positional[2];
  grpc::Status status = cli.client->DeleteModel(name);
  if (!status.ok()) return Fail(cli, "model rm", status);
  if (cli.json_output) {
    std::cout << json{{"deleted", name}}.dump(2) << "\n";
  } else if (!cli.quiet) {
    std::fprintf(stderr, "%s: deleted\n", name.c_str());
  }
  return 0;
}

int ModelRender(Cli& cli) {
  if (cli.args.positional.size() < 3) return Usage("model render needs NAME");
  if (!cli.args.Has("out")) return Usage("model render needs --out FILE.png");
  pb::RenderModelRequest request;
  request.set_name(cli.args.positional[2]);
  try {
    request.set_pose_index(std::stoi(cli.args.Get("pose", "0")));
    request.set_width_px(std::stoi(cli.args.Get("width", "640")));
    request.set_height_px(std::stoi(cli.args.Get("height", "480")));
  } catch (const std::exception&) {
    return Usage("--pose, --width and --height need integers");
  }
  std::string png;
  grpc::Status status = cli.client->RenderModel(request, &png);
  if (!status.ok()) return Fail(cli, "model render", status);
  const std::string out = cli.args.Get("out");
  if (!WriteBytes(out, png)) {
    std::cerr << "affordctl: cannot write '" << out << "'\n";
    return 1;
  }
  if (cli.json_output) {
    std::cout << json{{"out", out}, {"bytes", png.size()}, {"pose", request.pose_index()}}.dump(2)
              << "\n";
  } else if (!cli.quiet) {
    std::fprintf(stderr, "wrote %s (%zu bytes)\n", out.c_str(), png.size());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Cli cli;
  std::string error;
  if (!afford::client::ParseCliArgs(
          argc, argv,
          {"json", "quiet", "replace", "help", "clear", "interactive", "all-poses", "wait",
           "no-combined", "parts-colours", "no-icp", "refine", "image-only-markers",
           "refine-every-frame", "points", "no-material-colours"},
          cli.args, error)) {
    return Usage(error);
  }
  if (cli.args.Has("help") || cli.args.positional.empty()) {
    std::cout << kUsage << kConnectionUsage;
    return cli.args.positional.empty() && !cli.args.Has("help") ? 2 : 0;
  }
  cli.json_output = cli.args.Has("json");
  cli.quiet = cli.args.Has("quiet");
  afford::client::ClientOptions options;
  if (!ConnectionOptions(cli, options, error)) return Usage(error);
  // A recorded sequence of hundreds of frames streams over one call.
  if (cli.args.positional[0] == "annotate") options.deadline_s = 6 * 3600;
  if (cli.args.Has("deadline-s")) {
    const std::optional<double> seconds = ParseSeconds(cli.args.Get("deadline-s"));
    if (!seconds || *seconds > 7 * 24 * 3600)
      return Usage("--deadline-s needs a number of seconds above 0, at most a week");
    options.deadline_s = static_cast<int>(std::ceil(*seconds));
  }
  cli.client = std::make_unique<AffordanceClient>(options);

  const std::vector<std::string>& p = cli.args.positional;
  if (p[0] == "model" && p.size() >= 2) {
    if (p[1] == "add") return ModelAdd(cli);
    if (p[1] == "list") return ModelList(cli);
    if (p[1] == "show") return ModelShow(cli);
    if (p[1] == "rm") return ModelRemove(cli);
    if (p[1] == "render") return ModelRender(cli);
    if (p[1] == "parts") return ModelParts(cli);
  }
  if (p[0] == "eval" && p.size() >= 2 && p[1] == "segmentation") return EvalSegmentation(cli);
  if (p[0] == "annotate") return Annotate(cli);
  if (p[0] == "label") return Label(cli);
  if (p[0] == "train") return Train(cli);
  if (p[0] == "jobs") return Jobs(cli);
  if (p[0] == "job" && p.size() >= 2 && p[1] == "cancel") return JobCancel(cli);
  if (p[0] == "classifiers") return Classifiers(cli);
  if (p[0] == "health") return Health(cli);
  return Usage("unknown command '" + p[0] + (p.size() > 1 ? " " + p[1] : "") + "'");
}
