// afford: the robot-side CLI of the affordance service. Sends depth frames to Recognize (one
// frame) or RecognizeStream (a folder or list of frames) and prints what was found: each
// object's model, pose, stable pose and affordances. `--json` output is documented in the
// docs/cli.md and kept stable; messages go to stderr.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "client/affordance_client.h"
#include "client/affordctl_common.h"
#include "client/cli_args.h"
#include "client/frame_files.h"

namespace afford::ctl {
const char kProgram[] = "afford";
const char kUsage[] =
    "usage: afford [--server HOST:PORT] [--json] COMMAND ...\n"
    "\n"
    "  recognize FRAME --fx F --fy F --cx C --cy C [--depth-scale S] [--rgb IMAGE]\n"
    "            [--models a,b] [--max-objects N] [--descriptor cvfh|vfh|esf] [--k N]\n"
    "            [--deadline-ms MS] [--min-confidence C] [--overlay OUT.png] [--labels OUT.png]\n"
    "            [--explain] [--stacks-without-step] [--min-colour-agreement A]\n"
    "            [--no-pcd-colours] [--no-convex-parts]\n"
    "      FRAME: a 16-bit depth PNG, a 16-bit or float TIFF, or an organised PCD cloud\n"
    "      (intrinsics are fitted to a PCD's points when not given; its rgb/rgba colours are\n"
    "      sent as the frame's colour image unless --rgb gives one or --no-pcd-colours).\n"
    "      --depth-scale: depth units per metre of 16-bit files (default 1000, millimetres;\n"
    "      TUM 5000; YCB-Video 10000). --overlay writes the frame with each model drawn in its\n"
    "      pose; --labels the part-label image (paper 001 palette) of the models in the poses\n"
    "      found.\n"
    "      --min-confidence: answers less likely right than C (0..1, default 0.5) come back\n"
    "      as unknown objects. --explain: what came of every cluster: the model named with\n"
    "      its confidence and evidence, or the model that fitted best and why it was refused;\n"
    "      under each, the other models tried on it and why they were not the answer.\n"
    "      --stacks-without-step: also look for objects stacked on one as wide (a can on the\n"
    "      same can), which show no step in their outline; slower on cluttered frames.\n"
    "      --no-convex-parts: do not cut unsure clusters at their concave creases into\n"
    "      touching objects (faster on cluttered frames, fewer objects found).\n"
    "      --min-colour-agreement: with a colour image (registered to the depth), an answer\n"
    "      whose model's mesh has vertex colours must have them on at least share A of its\n"
    "      surface seen (0..1, default 0.5; 0: no check), else it comes back as an unknown\n"
    "      object.\n"
    "  stream FRAME|DIR ... (same options; --overlay-dir DIR for one picture per frame)\n"
    "      Streams the frames over one call (a folder: its .png/.tif/.tiff/.pcd files by name)\n"
    "      and prints one line (or one JSON object per line) per frame with its timing.\n"
    "  labels POSES.json --fx F --fy F --cx C --cy C [--width W] [--height H] --out OUT.png\n"
    "         [--index-out INDEX.png] [--points]\n"
    "      The part-label image of posed models (POSES.json: the `objects` of recognize --json,\n"
    "      or any {\"objects\": [{\"model\", \"camera_from_object\"}]}): rasterised, or with\n"
    "      --points the paper's vertex projection drawn far to near.\n"
    "\n";
}  // namespace afford::ctl

namespace {

namespace fs = std::filesystem;
using afford::client::AffordanceClient;
using namespace afford::ctl;  // NOLINT: the command helpers

// Null where the colours were not compared.
json ColourCheckJson(bool measured, const pb::ColourCheck& c) {
  if (!measured) return json();
  return {{"pixels_compared", c.pixels_compared()}, {"agreement", c.agreement()}};
}

json PlaneJson(const pb::Plane& plane) {
  return {{"normal", Vec(plane.normal())}, {"offset_m", plane.offset_m()}};
}

// The other models tried on a cluster, best first.
json OtherFitsJson(const google::protobuf::RepeatedPtrField<pb::OtherFit>& fits) {
  json out = json::array();
  for (const pb::OtherFit& f : fits) {
    out.push_back({{"model", f.model()},
                   {"score", f.score()},
                   {"model_support", f.model_support()},
                   {"cluster_explained", f.cluster_explained()},
                   {"reason", f.reason()}});
  }
  return out;
}

// An unknown object's estimated affordances, keyed by name, as the objects' are.
json EstimatedAffordancesJson(const pb::UnknownObject& u) {
  json affordances = json::object();
  for (const pb::AffordanceValue& a : u.affordances()) {
    affordances[AffordanceName(a.affordance())] = AffordanceValueJson(a);
  }
  return affordances;
}

json RecognitionJson(const pb::RecognizeResponse& r) {
  json j;
  j["frame_id"] = r.frame_id();
  j["support_plane"] = r.has_support_plane() ? PlaneJson(r.support_plane()) : json();
  j["clusters"] = r.clusters();
  j["depth_noise_at_1m_m"] = r.depth_noise_at_1m_m();
  j["classifier_version"] = r.classifier_version();
  j["models_without_views"] = r.models_without_views();
  j["timings_ms"] = {{"decode", r.timings().decode_ms()},
                     {"segment", r.timings().segment_ms()},
                     {"recognize", r.timings().recognize_ms()},
                     {"affordances", r.timings().affordances_ms()},
                     {"total", r.timings().total_ms()}};
  j["objects"] = json::array();
  for (const pb::RecognizedObject& o : r.objects()) {
    json affordances = json::object();
    for (const pb::ObjectAffordance& a : o.affordances()) {
      json value = AffordanceValueJson(a.value());
      if (a.target_stable_pose() >= 0) {
        value["target_stable_pose"] = a.target_stable_pose();
        value["reorientation"] = MatrixJson(a.reorientation());
        value["reorientation_deg"] = a.reorientation_angle_rad() * 180 / M_PI;
      }
      affordances[AffordanceName(a.value().affordance())] = value;
    }
    j["objects"].push_back({{"model", o.model()},
                            {"model_id", o.model_id()},
                            {"score", o.score()},
                            {"rmse_m", o.rmse_m()},
                            {"model_support", o.model_support()},
                            {"cluster_explained", o.cluster_explained()},
                            {"confidence", o.confidence()},
                            {"evidence",
                             {{"score_margin", o.evidence().score_margin()},
                              {"rmse_to_noise", o.evidence().rmse_to_noise()},
                              {"extents_mismatch", o.evidence().extents_mismatch()}}},
                            {"fitted_scale", o.fitted_scale()},
                            {"cluster_points", o.cluster_points()},
                            {"support_plane", PlaneJson(o.support_plane())},
                            {"camera_from_object", MatrixJson(o.camera_from_object())},
                            {"stable_pose", o.has_stable_pose() ? json(o.stable_pose()) : json()},
                            {"affordances", affordances},
                            {"colour", ColourCheckJson(o.has_colour(), o.colour())},
                            {"other_fits", OtherFitsJson(o.other_fits())}});
  }
  j["unknown_objects"] = json::array();
  for (const pb::UnknownObject& u : r.unknown_objects()) {
    json axes = json::array();
    for (const pb::Vec3& a : u.box().axes()) axes.push_back(Vec(a));
    j["unknown_objects"].push_back(
        {{"box",
          {{"centre", Vec(u.box().centre())},
           {"axes", axes},
           {"extents_m", Vec(u.box().extents_m())}}},
         {"support_plane", PlaneJson(u.support_plane())},
         {"height_m", u.height_m()},
         {"pixel_box",
          {{"x_min", u.pixel_box().x_min()},
           {"y_min", u.pixel_box().y_min()},
           {"x_max", u.pixel_box().x_max()},
           {"y_max", u.pixel_box().y_max()}}},
         {"cluster_points", u.cluster_points()},
         {"resembled_model", u.resembled_model().empty() ? json() : json(u.resembled_model())},
         {"resembled_score", u.resembled_score()},
         {"resembled_confidence", u.resembled_confidence()},
         {"reason", u.reason()},
         {"affordances", EstimatedAffordancesJson(u)},
         {"resembled_colour", ColourCheckJson(u.has_resembled_colour(), u.resembled_colour())},
         {"other_fits", OtherFitsJson(u.other_fits())}});
  }
  return j;
}

void PrintOtherFits(const google::protobuf::RepeatedPtrField<pb::OtherFit>& fits) {
  for (const pb::OtherFit& f : fits) {
    std::printf("      also tried %s: score %.3f (support %.3f, explained %.3f): %s\n",
                f.model().c_str(), f.score(), f.model_support(), f.cluster_explained(),
                f.reason().c_str());
  }
}

// Every cluster and what came of it: a named object with the two halves of its score, or an
// unknown one with the best fit and why it was refused; under each, the other models tried
// on it and why they were not the answer.
void PrintExplanation(const pb::RecognizeResponse& r) {
  std::printf("  what came of the %d cluster(s):\n", r.clusters());
  for (const pb::RecognizedObject& o : r.objects()) {
    std::printf(
        "    named %s: confidence %.3f, score %.3f (support %.3f, explained %.3f; margin %.3f, "
        "rmse/noise %.2f, extents mismatch %.2f, fits at scale %.3f), %d points\n",
        o.model().c_str(), o.confidence(), o.score(), o.model_support(), o.cluster_explained(),
        o.evidence().score_margin(), o.evidence().rmse_to_noise(), o.evidence().extents_mismatch(),
        o.fitted_scale(), o.cluster_points());
    if (o.has_colour()) {
      std::printf("      colour: %.3f of %d pixels of its surface have its colour\n",
                  o.colour().agreement(), o.colour().pixels_compared());
    }
    PrintOtherFits(o.other_fits());
  }
  for (const pb::UnknownObject& u : r.unknown_objects()) {
    std::printf("    refused, %d points: %s\n", u.cluster_points(), u.reason().c_str());
    PrintOtherFits(u.other_fits());
  }
}

void PrintRecognitionText(const std::string& frame, const pb::RecognizeResponse& r) {
  std::printf("%s: %d object(s) of %d cluster(s), %.1f ms in the server\n", frame.c_str(),
              r.objects_size(), r.clusters(), r.timings().total_ms());
  if (!r.has_support_plane()) std::printf("  no table plane found\n");
  for (const pb::RecognizedObject& o : r.objects()) {
    const auto& m = o.camera_from_object().m();
    // Standing on a raised surface (a desk above the floor): how high above the dominant
    // plane, for planes near parallel (offsets differ by the height).
    std::string raised;
    const double height = r.support_plane().offset_m() - o.support_plane().offset_m();
    if (r.has_support_plane() && o.has_support_plane() && std::abs(height) > 0.05) {
      char text[64];
      std::snprintf(text, sizeof(text), "  on a surface %.2f m above the dominant plane", height);
      raised = text;
    }
    std::printf("  %-16s confidence %.2f  score %.2f  at (%.3f, %.3f, %.3f) m  %s%s\n",
                o.model().c_str(), o.confidence(), o.score(), m.size() == 16 ? m[3] : 0.0,
                m.size() == 16 ? m[7] : 0.0, m.size() == 16 ? m[11] : 0.0,
                o.has_stable_pose() ? ("stable pose " + std::to_string(o.stable_pose())).c_str()
                                    : "no stable pose",
                raised.c_str());
    std::string available, hidden;
    for (const pb::ObjectAffordance& a : o.affordances()) {
      const std::string name = AffordanceName(a.value().affordance());
      if (a.value().state() == pb::AVAILABLE) available += " " + name;
      if (a.value().state() == pb::HIDDEN) {
        char turn[64];
        std::snprintf(turn, sizeof(turn), " (turn %.0f deg to pose %d)",
                      a.reorientation_angle_rad() * 180 / M_PI, a.target_stable_pose());
        hidden += " " + name + turn;
      }
    }
    std::printf("    available:%s\n", available.empty() ? " none" : available.c_str());
    if (!hidden.empty()) std::printf("    hidden:%s\n", hidden.c_str());
  }
  for (const pb::UnknownObject& u : r.unknown_objects()) {
    std::printf("  %-16s %.2f x %.2f x %.2f m at (%.3f, %.3f, %.3f) m, %d points\n", "unknown",
                u.box().extents_m().x(), u.box().extents_m().y(), u.box().extents_m().z(),
                u.box().centre().x(), u.box().centre().y(), u.box().centre().z(),
                u.cluster_points());
    std::printf("    %s\n", u.reason().c_str());
    std::string estimated;
    for (const pb::AffordanceValue& a : u.affordances()) {
      if (a.state() != pb::AVAILABLE) continue;
      char text[96];
      std::snprintf(text, sizeof(text), " %s (%.2f)", AffordanceName(a.affordance()).c_str(),
                    a.confidence());
      estimated += text;
    }
    std::printf("    affords by its shape:%s\n", estimated.empty() ? " none" : estimated.c_str());
  }
  if (r.models_without_views_size() > 0) {
    std::printf("  %d model(s) not recognisable yet (views pending)\n",
                r.models_without_views_size());
  }
}

// Frame-file options and recognition options from the command line.
bool ReadOptions(const Cli& cli, afford::client::FrameFileOptions& files, pb::RecognizeOptions& o,
                 int& deadline_ms, std::string& error) {
  std::optional<double> scale, max_objects, k, deadline, min_confidence, min_colour;
  if (!ParseNumber(cli, "fx", files.fx_px, error) || !ParseNumber(cli, "fy", files.fy_px, error) ||
      !ParseNumber(cli, "cx", files.cx_px, error) || !ParseNumber(cli, "cy", files.cy_px, error) ||
      !ParseNumber(cli, "depth-scale", scale, error) ||
      !ParseNumber(cli, "max-objects", max_objects, error) || !ParseNumber(cli, "k", k, error) ||
      !ParseNumber(cli, "deadline-ms", deadline, error) ||
      !ParseNumber(cli, "min-confidence", min_confidence, error) ||
      !ParseNumber(cli, "min-colour-agreement", min_colour, error)) {
    return false;
  }
  if (min_confidence) o.set_min_confidence(*min_confidence);
  if (min_colour) o.set_min_colour_agreement(*min_colour);
  o.set_stacks_without_step(cli.args.Has("stacks-without-step"));
  if (cli.args.Has("no-convex-parts")) o.set_convex_parts(false);
  if (scale && !(*scale > 0 && std::isfinite(*scale))) {
    // The server reads 0 as "not given" (millimetres): refused here, not silently changed.
    error =
        "--depth-scale must be a positive number of depth units per metre (1000: "
        "millimetres); got " +
        cli.args.Get("depth-scale");
    return false;
  }
  if (scale) files.depth_units_per_m = *scale;
  files.rgb_path = cli.args.Get("rgb");
  files.pcd_colour = !cli.args.Has("no-pcd-colours");
  if (max_objects) o.set_max_objects(static_cast<int>(*max_objects));
  if (k) o.set_k_neighbours(static_cast<int>(*k));
  deadline_ms = deadline ? static_cast<int>(*deadline) : 0;
  o.set_view_descriptor(cli.args.Get("descriptor"));
  std::string models = cli.args.Get("models");
  for (size_t start = 0; start < models.size();) {
    const size_t comma = std::min(models.find(',', start), models.size());
    if (comma > start) o.add_models(models.substr(start, comma - start));
    start = comma + 1;
  }
  return true;
}

int Recognize(Cli& cli) {
  if (cli.args.positional.size() != 2) return Usage("recognize takes one FRAME file");
  afford::client::FrameFileOptions files;
  pb::RecognizeRequest request;
  int deadline_ms = 0;
  std::string error;
  if (!ReadOptions(cli, files, *request.mutable_options(), deadline_ms, error)) return Usage(error);
  const std::string path = cli.args.positional[1];
  if (!afford::client::LoadDepthFrame(path, files, request.mutable_frame(), &error)) {
    std::cerr << "afford: " << error << "\n";
    return 2;
  }
  const std::string overlay = cli.args.Get("overlay");
  request.mutable_options()->set_return_overlay(!overlay.empty());
  const std::string labels = cli.args.Get("labels");
  request.mutable_options()->set_return_part_labels(!labels.empty());
  pb::RecognizeResponse response;
  const auto start = std::chrono::steady_clock::now();
  const grpc::Status status = cli.client->Recognize(request, &response, deadline_ms);
  const double round_trip_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (!status.ok()) return Fail(cli, "recognize " + path, status);
  if (!overlay.empty() && !WriteBytes(overlay, response.overlay_png())) {
    std::cerr << "afford: cannot write " << overlay << "\n";
    return 1;
  }
  if (!labels.empty() && !WriteBytes(labels, response.part_labels_png())) {
    std::cerr << "afford: cannot write " << labels << "\n";
    return 1;
  }
  if (cli.json_output) {
    json j = RecognitionJson(response);
    j["frame"] = path;
    j["round_trip_ms"] = round_trip_ms;
    std::cout << j.dump(2) << "\n";
  } else {
    PrintRecognitionText(path, response);
    if (cli.args.Has("explain")) PrintExplanation(response);
    std::printf("  round trip %.1f ms\n", round_trip_ms);
  }
  return 0;
}

int Labels(Cli& cli) {
  if (cli.args.positional.size() != 2) return Usage("labels takes one POSES.json file");
  if (!cli.args.Has("out")) return Usage("labels needs --out FILE.png");
  pb::RenderLabelsRequest request;
  std::string error;
  if (!ReadPosedModels(cli.args.positional[1], request.mutable_models(), error)) {
    std::cerr << "afford: " << error << "\n";
    return 2;
  }
  std::optional<double> fx, fy, cx, cy, width, height;
  if (!ParseNumber(cli, "fx", fx, error) || !ParseNumber(cli, "fy", fy, error) ||
      !ParseNumber(cli, "cx", cx, error) || !ParseNumber(cli, "cy", cy, error) ||
      !ParseNumber(cli, "width", width, error) || !ParseNumber(cli, "height", height, error)) {
    return Usage(error);
  }
  if (!fx || !fy || !cx || !cy) return Usage("labels needs --fx --fy --cx --cy");
  request.mutable_intrinsics()->set_fx_px(*fx);
  request.mutable_intrinsics()->set_fy_px(*fy);
  request.mutable_intrinsics()->set_cx_px(*cx);
  request.mutable_intrinsics()->set_cy_px(*cy);
  request.set_width_px(width ? static_cast<int>(*width) : 640);
  request.set_height_px(height ? static_cast<int>(*height) : 480);
  request.set_mode(cli.args.Has("points") ? pb::POINT_PROJECTION : pb::RASTERIZE);
  pb::RenderLabelsResponse response;
  const grpc::Status status = cli.client->RenderLabels(request, &response);
  if (!status.ok()) return Fail(cli, "labels", status);
  const std::string out = cli.args.Get("out"), index_out = cli.args.Get("index-out");
  if (!WriteBytes(out, response.palette_png()) ||
      (!index_out.empty() && !WriteBytes(index_out, response.index_png()))) {
    std::cerr << "afford: cannot write the label images\n";
    return 1;
  }
  if (cli.json_output) {
    std::cout
        << json{{"out", out}, {"index_out", index_out}, {"models", request.models_size()}}.dump(2)
        << "\n";
  }
  return 0;
}

std::vector<std::string> FramePaths(const std::vector<std::string>& args) {
  std::vector<std::string> out;
  for (const std::string& a : args) {
    if (!fs::is_directory(a)) {
      out.push_back(a);
      continue;
    }
    std::vector<std::string> in_dir;
    for (const auto& entry : fs::directory_iterator(a)) {
      const std::string ext = ExtensionOf(entry.path());
      if (entry.is_regular_file() &&
          (ext == "png" || ext == "tif" || ext == "tiff" || ext == "pcd")) {
        in_dir.push_back(entry.path().string());
      }
    }
    std::sort(in_dir.begin(), in_dir.end());
    out.insert(out.end(), in_dir.begin(), in_dir.end());
  }
  return out;
}

int Stream(Cli& cli) {
  if (cli.args.positional.size() < 2) return Usage("stream takes FRAME files or folders");
  afford::client::FrameFileOptions files;
  pb::RecognizeOptions options;
  int deadline_ms = 0;
  std::string error;
  if (!ReadOptions(cli, files, options, deadline_ms, error)) return Usage(error);
  const std::string overlay_dir = cli.args.Get("overlay-dir");
  options.set_return_overlay(!overlay_dir.empty());
  if (!overlay_dir.empty()) fs::create_directories(overlay_dir);
  const std::vector<std::string> paths =
      FramePaths({cli.args.positional.begin() + 1, cli.args.positional.end()});
  if (paths.empty()) return Usage("no frames found");
  size_t next = 0;
  bool load_failed = false;
  std::vector<double> round_trips;
  auto sent_at = std::chrono::steady_clock::now();
  const grpc::Status status = cli.client->RecognizeStream(
      [&](pb::RecognizeRequest* request) {
        if (next >= paths.size()) return false;
        if (!afford::client::LoadDepthFrame(paths[next], files, request->mutable_frame(), &error)) {
          std::cerr << "afford: " << error << "\n";
          load_failed = true;
          return false;
        }
        *request->mutable_options() = options;
        request->set_frame_id(static_cast<int64_t>(next));
        ++next;
        sent_at = std::chrono::steady_clock::now();
        return true;
      },
      [&](const pb::RecognizeResponse& response) {
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - sent_at)
                .count();
        round_trips.push_back(ms);
        const std::string& path = paths[static_cast<size_t>(response.frame_id())];
        if (!overlay_dir.empty()) {
          WriteBytes(
              (fs::path(overlay_dir) / (fs::path(path).stem().string() + "-overlay.png")).string(),
              response.overlay_png());
        }
        if (cli.json_output) {
          json j = RecognitionJson(response);
          j["frame"] = path;
          j["round_trip_ms"] = ms;
          std::cout << j.dump() << "\n";
        } else {
          PrintRecognitionText(path, response);
          std::printf("  round trip %.1f ms\n", ms);
        }
        return true;
      });
  if (!status.ok()) return Fail(cli, "stream", status);
  if (load_failed) return 2;
  std::vector<double> sorted = round_trips;
  std::sort(sorted.begin(), sorted.end());
  if (!sorted.empty()) {
    std::fprintf(stderr, "afford: %zu frames, median round trip %.1f ms, max %.1f ms\n",
                 sorted.size(), sorted[sorted.size() / 2], sorted.back());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Cli cli;
  std::string error;
  if (!afford::client::ParseCliArgs(argc, argv,
                                    {"json", "help", "points", "explain", "stacks-without-step",
                                     "no-pcd-colours", "no-convex-parts"},
                                    cli.args, error)) {
    return Usage(error);
  }
  if (cli.args.Has("help") || cli.args.positional.empty()) {
    std::cout << kUsage << kConnectionUsage;
    return cli.args.positional.empty() && !cli.args.Has("help") ? 2 : 0;
  }
  cli.json_output = cli.args.Has("json");
  afford::client::ClientOptions options;
  if (!ConnectionOptions(cli, options, error)) return Usage(error);
  options.deadline_s = 60;
  cli.client = std::make_unique<AffordanceClient>(options);
  const std::string& command = cli.args.positional[0];
  if (command == "recognize") return Recognize(cli);
  if (command == "stream") return Stream(cli);
  if (command == "labels") return Labels(cli);
  return Usage("unknown command '" + command + "'");
}
