// affordctl annotate: the paper's semi-automatic annotation (paper 001 §4) as commands.
//   annotate first: place each model near its object (a rough pose in a poses file), refine
//     it by ICP on the depth (RefinePose), fine-tune by steps (--nudge), check the overlay.
//   annotate sequence: the first frame's poses, the camera motion from ArUco markers and a
//     label image for every frame of a recorded sequence (AnnotateSequence), written as a
//     dataset (layout in docs/part_affordances.md).

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "client/affordctl_common.h"
#include "client/frame_files.h"

namespace afford::ctl {
namespace {

namespace fs = std::filesystem;

json PoseJson(const pb::PosedModel& p) {
  return {{"model", p.model()}, {"camera_from_object", MatrixJson(p.camera_from_object())}};
}

bool ReadIntrinsics(const Cli& cli, afford::client::FrameFileOptions& files, std::string& error) {
  std::optional<double> scale;
  if (!ParseNumber(cli, "fx", files.fx_px, error) || !ParseNumber(cli, "fy", files.fy_px, error) ||
      !ParseNumber(cli, "cx", files.cx_px, error) || !ParseNumber(cli, "cy", files.cy_px, error) ||
      !ParseNumber(cli, "depth-scale", scale, error)) {
    return false;
  }
  if (!files.fx_px || !files.fy_px || !files.cx_px || !files.cy_px) {
    error = "give the camera's --fx --fy --cx --cy";
    return false;
  }
  if (scale) files.depth_units_per_m = *scale;
  return true;
}

// "NAME:dx,dy,dz,droll,dpitch,dyaw": metres and degrees. False with `error` otherwise.
bool ParseStep(const std::string& spec, std::string& name, std::vector<double>& v,
               std::string& error) {
  const size_t colon = spec.find(':');
  v.clear();
  if (colon != std::string::npos) {
    const std::string rest = spec.substr(colon + 1);
    for (size_t start = 0; start <= rest.size();) {
      const size_t comma = std::min(rest.find(',', start), rest.size());
      try {
        v.push_back(std::stod(rest.substr(start, comma - start)));
      } catch (const std::exception&) {
        break;
      }
      start = comma + 1;
    }
  }
  if (colon == std::string::npos || colon == 0 || v.size() != 6) {
    error = "expected NAME:dx,dy,dz,droll,dpitch,dyaw (metres, degrees); got '" + spec + "'";
    return false;
  }
  name = spec.substr(0, colon);
  return true;
}

// The paper's step move: turn by Rz(yaw) Ry(pitch) Rx(roll) about the object's origin, then
// move, both in the camera frame.
void StepPose(const std::vector<double>& v, pb::PosedModel& pose) {
  auto* m = pose.mutable_camera_from_object()->mutable_m();
  Eigen::Matrix<double, 4, 4, Eigen::RowMajor> camera_from_object;
  for (int i = 0; i < 16; ++i) camera_from_object.data()[i] = m->Get(i);
  const Eigen::Matrix3d step = (Eigen::AngleAxisd(v[5] * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(v[4] * M_PI / 180, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(v[3] * M_PI / 180, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  camera_from_object.topLeftCorner<3, 3>() = step * camera_from_object.topLeftCorner<3, 3>();
  camera_from_object.topRightCorner<3, 1>() += Eigen::Vector3d(v[0], v[1], v[2]);
  for (int i = 0; i < 16; ++i) m->Set(i, camera_from_object.data()[i]);
}

// The label image over the colour image: what an annotator checks.
bool WriteOverlay(const std::string& rgb_png, const std::string& palette_png,
                  const std::string& path) {
  const cv::Mat rgb =
      cv::imdecode(std::vector<uchar>(rgb_png.begin(), rgb_png.end()), cv::IMREAD_COLOR);
  const cv::Mat labels =
      cv::imdecode(std::vector<uchar>(palette_png.begin(), palette_png.end()), cv::IMREAD_COLOR);
  if (rgb.empty() || labels.empty() || rgb.size() != labels.size()) return false;
  cv::Mat out = rgb.clone();
  for (int y = 0; y < out.rows; ++y) {
    for (int x = 0; x < out.cols; ++x) {
      const cv::Vec3b l = labels.at<cv::Vec3b>(y, x);
      if (l == cv::Vec3b(0, 0, 0)) continue;
      cv::Vec3b& p = out.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) p[c] = static_cast<uchar>((p[c] + 2 * l[c]) / 3);
    }
  }
  return cv::imwrite(path, out);
}

int AnnotateFirst(Cli& cli) {
  if (cli.args.positional.size() != 3) return Usage("annotate first needs DEPTH.png");
  if ((!cli.args.Has("poses") && !cli.args.Has("place")) || !cli.args.Has("out")) {
    return Usage(
        "annotate first needs --poses ROUGH.json or --place NAME:x,y,z,roll,pitch,yaw, "
        "and --out POSES.json");
  }
  afford::client::FrameFileOptions files;
  std::string error;
  if (!ReadIntrinsics(cli, files, error)) return Usage(error);
  files.rgb_path = cli.args.Get("rgb");
  pb::DepthFrame frame;
  if (!afford::client::LoadDepthFrame(cli.args.positional[2], files, &frame, &error)) {
    std::cerr << kProgram << ": " << error << "\n";
    return 2;
  }
  google::protobuf::RepeatedPtrField<pb::PosedModel> objects;
  if (cli.args.Has("poses") && !ReadPosedModels(cli.args.Get("poses"), &objects, error)) {
    std::cerr << kProgram << ": " << error << "\n";
    return 2;
  }
  // Rough poses on the command line: each a step from the camera's origin.
  const std::string place = cli.args.Get("place");
  for (size_t start = 0; start < place.size();) {
    const size_t end = std::min(place.find(';', start), place.size());
    const std::string spec = place.substr(start, end - start);
    std::string name;
    std::vector<double> v;
    if (!ParseStep(spec, name, v, error)) return Usage("--place: " + error);
    pb::PosedModel* posed = objects.Add();
    posed->set_model(name);
    for (int i = 0; i < 16; ++i) posed->mutable_camera_from_object()->add_m(i % 5 == 0 ? 1 : 0);
    StepPose(v, *posed);
    start = end + 1;
  }
  json out_objects = json::array();
  for (pb::PosedModel& object : objects) {
    json entry;
    if (!cli.args.Has("no-icp")) {
      pb::RefinePoseRequest request;
      *request.mutable_frame() = frame;
      *request.mutable_initial() = object;
      pb::RefinePoseResponse response;
      const grpc::Status status = cli.client->RefinePose(request, &response);
      if (!status.ok()) return Fail(cli, "annotate first: " + object.model(), status);
      *object.mutable_camera_from_object() = response.camera_from_object();
      entry = {{"fitness", response.fitness()},
               {"rmse_m", response.rmse_m()},
               {"converged", response.converged()}};
      if (!cli.quiet) {
        std::fprintf(stderr, "%-16s ICP fitness %.3f, rmse %.2f mm%s\n", object.model().c_str(),
                     response.fitness(), 1000 * response.rmse_m(),
                     response.converged() ? "" : " (not converged)");
      }
    }
    out_objects.push_back(entry);
  }
  if (cli.args.Has("nudge")) {
    std::string name;
    std::vector<double> v;
    if (!ParseStep(cli.args.Get("nudge"), name, v, error)) return Usage("--nudge: " + error);
    bool found = false;
    for (pb::PosedModel& p : objects) {
      if (p.model() == name) {
        StepPose(v, p);
        found = true;
      }
    }
    if (!found) return Usage("--nudge names '" + name + "', which is not among the objects");
  }
  json poses = {{"objects", json::array()}};
  for (int i = 0; i < objects.size(); ++i) {
    json p = PoseJson(objects[i]);
    if (!out_objects[i].is_null()) p["icp"] = out_objects[i];
    poses["objects"].push_back(p);
  }
  if (!WriteBytes(cli.args.Get("out"), poses.dump(2) + "\n")) {
    std::cerr << kProgram << ": cannot write '" << cli.args.Get("out") << "'\n";
    return 1;
  }
  if (cli.args.Has("overlay")) {
    if (frame.rgb_png().empty()) return Usage("--overlay needs --rgb COLOR.png");
    pb::RenderLabelsRequest request;
    *request.mutable_intrinsics() = frame.intrinsics();
    request.set_width_px(frame.width_px());
    request.set_height_px(frame.height_px());
    *request.mutable_models() = objects;
    pb::RenderLabelsResponse labels;
    const grpc::Status status = cli.client->RenderLabels(request, &labels);
    if (!status.ok()) return Fail(cli, "annotate first (overlay)", status);
    if (!WriteOverlay(frame.rgb_png(), labels.palette_png(), cli.args.Get("overlay"))) {
      std::cerr << kProgram << ": cannot write the overlay\n";
      return 1;
    }
  }
  if (cli.json_output) std::cout << poses.dump(2) << "\n";
  return 0;
}

struct FramePair {
  std::string name;  // output file stem
  fs::path colour, depth;
};

// DIR/rgb/*.png with DIR/depth/*.png of the same names (this tool's own layout), or
// DIR/NAME-color.png with DIR/NAME-depth.png (YCB-Video, PoseCNN).
std::vector<FramePair> FindFrames(const fs::path& dir, std::string& error) {
  std::vector<FramePair> frames;
  std::error_code ec;
  if (fs::is_directory(dir / "rgb") && fs::is_directory(dir / "depth")) {
    for (const auto& e : fs::directory_iterator(dir / "rgb", ec)) {
      const fs::path depth = dir / "depth" / e.path().filename();
      if (ExtensionOf(e.path()) == "png" && fs::exists(depth)) {
        frames.push_back({e.path().stem().string(), e.path(), depth});
      }
    }
  } else {
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string file = e.path().filename().string();
      const std::string suffix = "-color.png";
      if (file.size() <= suffix.size() ||
          file.compare(file.size() - suffix.size(), suffix.size(), suffix)) {
        continue;
      }
      const std::string stem = file.substr(0, file.size() - suffix.size());
      const fs::path depth = dir / (stem + "-depth.png");
      if (fs::exists(depth)) frames.push_back({stem, e.path(), depth});
    }
  }
  std::sort(frames.begin(), frames.end(),
            [](const FramePair& a, const FramePair& b) { return a.name < b.name; });
  if (frames.empty()) {
    error = "no frames in '" + dir.string() +
            "': expected rgb/NAME.png with depth/NAME.png, or NAME-color.png with NAME-depth.png";
  }
  return frames;
}

void DrawProgressBar(size_t done, size_t total, double seconds) {
  const int width = 30;
  const int filled = static_cast<int>(width * done / std::max<size_t>(total, 1));
  std::fprintf(stderr, "\rannotate [%s%s] %zu/%zu frames, %.1f frames/s",
               std::string(filled, '#').c_str(), std::string(width - filled, ' ').c_str(), done,
               total, seconds > 0 ? done / seconds : 0.0);
  if (done == total) std::fprintf(stderr, "\n");
}

int AnnotateSequence(Cli& cli) {
  if (cli.args.positional.size() != 3) return Usage("annotate sequence needs DIR");
  if (!cli.args.Has("poses") || !cli.args.Has("out") || !cli.args.Has("marker-length")) {
    return Usage("annotate sequence needs --poses FIRST.json, --marker-length M and --out DIR");
  }
  afford::client::FrameFileOptions files;
  std::string error;
  if (!ReadIntrinsics(cli, files, error)) return Usage(error);
  std::optional<double> marker_length;
  if (!ParseNumber(cli, "marker-length", marker_length, error)) return Usage(error);
  const std::vector<FramePair> frames = FindFrames(cli.args.positional[2], error);
  if (frames.empty()) return Usage(error);
  pb::AnnotationSetup setup;
  if (!ReadPosedModels(cli.args.Get("poses"), setup.mutable_objects(), error)) {
    std::cerr << kProgram << ": " << error << "\n";
    return 2;
  }
  setup.set_marker_dictionary(cli.args.Get("dictionary"));
  setup.set_marker_length_m(*marker_length);
  const std::string motion = cli.args.Get("motion", "joint");
  const std::map<std::string, pb::CameraMotionMethod> methods = {
      {"joint", pb::JOINT_PNP}, {"mean", pb::ROTATION_MEAN}, {"paper", pb::PAPER_EULER}};
  if (!methods.count(motion)) return Usage("--motion must be joint, mean or paper");
  setup.set_motion(methods.at(motion));
  setup.set_refine_first_frame(cli.args.Has("refine"));
  setup.set_image_only_markers(cli.args.Has("image-only-markers"));
  setup.set_refine_every_frame(cli.args.Has("refine-every-frame"));
  setup.set_mode(cli.args.Has("points") ? pb::POINT_PROJECTION : pb::RASTERIZE);

  const fs::path out = cli.args.Get("out");
  std::error_code ec;
  for (const char* sub : {"rgb", "depth", "labels", "label_index", "poses"}) {
    fs::create_directories(out / sub, ec);
    if (ec) {
      std::cerr << kProgram << ": cannot create '" << (out / sub).string() << "'\n";
      return 1;
    }
  }
  size_t sent = 0, received = 0;
  bool load_failed = false, write_failed = false;
  json skipped = json::array();
  double spread_sum = 0;
  int annotated = 0;
  const auto start = std::chrono::steady_clock::now();
  const bool progress = !cli.quiet && ::isatty(STDERR_FILENO);
  const grpc::Status status = cli.client->AnnotateSequence(
      [&](pb::AnnotateFrameRequest* request) {
        if (sent == frames.size()) return false;
        afford::client::FrameFileOptions frame_files = files;
        frame_files.rgb_path = frames[sent].colour.string();
        if (!afford::client::LoadDepthFrame(frames[sent].depth.string(), frame_files,
                                            request->mutable_frame(), &error)) {
          load_failed = true;
          return false;
        }
        if (sent == 0) *request->mutable_setup() = setup;
        request->set_frame_id(static_cast<int64_t>(sent));
        ++sent;
        return true;
      },
      [&](const pb::AnnotateFrameResponse& r) {
        const FramePair& f = frames[static_cast<size_t>(r.frame_id())];
        const std::string png = f.name + ".png";
        fs::copy_file(f.colour, out / "rgb" / png, fs::copy_options::overwrite_existing, ec);
        fs::copy_file(f.depth, out / "depth" / png, fs::copy_options::overwrite_existing, ec);
        json pose = {{"frame", f.name},
                     {"camera_found", r.camera_found()},
                     {"markers_seen", r.markers_seen()}};
        if (r.camera_found()) {
          pose["first_from_current"] = MatrixJson(r.first_from_current());
          pose["markers_used"] = r.markers_used();
          pose["markers_rejected"] = r.markers_rejected();
          pose["marker_spread_deg"] = r.marker_spread_deg();
          if (setup.refine_every_frame()) pose["objects_refined"] = r.objects_refined();
          pose["objects"] = json::array();
          for (const pb::PosedModel& p : r.objects()) pose["objects"].push_back(PoseJson(p));
          if (!WriteBytes((out / "labels" / png).string(), r.palette_png()) ||
              !WriteBytes((out / "label_index" / png).string(), r.index_png())) {
            write_failed = true;
            return false;
          }
          ++annotated;
          spread_sum += r.marker_spread_deg();
        } else {
          pose["problem"] = r.problem();
          skipped.push_back({{"frame", f.name}, {"problem", r.problem()}});
        }
        for (const pb::RefinePoseResponse& refined : r.first_frame_refinement()) {
          pose["first_frame_icp"].push_back({{"fitness", refined.fitness()},
                                             {"rmse_m", refined.rmse_m()},
                                             {"converged", refined.converged()}});
        }
        if (!WriteBytes((out / "poses" / (f.name + ".json")).string(), pose.dump(2) + "\n")) {
          write_failed = true;
          return false;
        }
        ++received;
        if (progress) {
          DrawProgressBar(
              received, frames.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        }
        return true;
      });
  if (!status.ok()) return Fail(cli, "annotate sequence", status);
  if (load_failed) {
    std::cerr << kProgram << ": " << error << "\n";
    return 2;
  }
  if (write_failed) {
    std::cerr << kProgram << ": cannot write into '" << out.string() << "'\n";
    return 1;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  json camera = {{"fx_px", *files.fx_px},
                 {"fy_px", *files.fy_px},
                 {"cx_px", *files.cx_px},
                 {"cy_px", *files.cy_px},
                 {"depth_units_per_m", files.depth_units_per_m}};
  json summary = {{"frames", received},
                  {"annotated", annotated},
                  {"skipped", skipped},
                  {"seconds", seconds},
                  {"mean_marker_spread_deg", annotated ? spread_sum / annotated : 0.0},
                  {"camera", camera},
                  {"markers",
                   {{"dictionary",
                     setup.marker_dictionary().empty() ? "DICT_4X4_50" : setup.marker_dictionary()},
                    {"length_m", setup.marker_length_m()},
                    {"motion", motion}}}};
  if (!WriteBytes((out / "annotation.json").string(), summary.dump(2) + "\n")) {
    std::cerr << kProgram << ": cannot write '" << (out / "annotation.json").string() << "'\n";
    return 1;
  }
  if (cli.json_output) {
    std::cout << summary.dump(2) << "\n";
  } else if (!cli.quiet) {
    std::fprintf(stderr, "%d of %zu frames annotated in %.1f s (%zu without markers) -> %s\n",
                 annotated, received, seconds, skipped.size(), out.string().c_str());
  }
  return 0;
}

}  // namespace

int Annotate(Cli& cli) {
  const std::vector<std::string>& p = cli.args.positional;
  if (p.size() >= 2 && p[1] == "first") return AnnotateFirst(cli);
  if (p.size() >= 2 && p[1] == "sequence") return AnnotateSequence(cli);
  return Usage("annotate needs 'first' or 'sequence'");
}

}  // namespace afford::ctl
