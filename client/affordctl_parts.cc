// affordctl's part-affordance commands: model parts (counts and a picture), part-label
// options of `model add`, and `eval segmentation` (IoU per label, paper 001 Table 3).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "client/affordctl_common.h"

namespace afford::ctl {
namespace {

namespace fs = std::filesystem;

struct PaletteEntry {
  const char* name;
  int r, g, b;
};

// Paper 001, Table 2, in the API's PartAffordance order (Background = 0). The server's
// palette is core/part_labels.cc; tests/integration checks that both agree pixel by pixel.
constexpr PaletteEntry kPalette[] = {
    {"Background", 0, 0, 0}, {"Contain", 255, 255, 0}, {"Cut", 255, 0, 0},
    {"Grasp", 0, 255, 0},    {"Pound", 160, 160, 160}, {"Scoop", 0, 255, 255},
    {"Stick", 0, 150, 0},    {"Support", 255, 0, 255}, {"Wrap-grasp", 0, 0, 255},
    {"None", 255, 255, 255},
};
constexpr int kLabels = sizeof kPalette / sizeof kPalette[0];

// The label of each pixel of a palette PNG; false with `error` (file, pixel, colour) for a
// colour farther than `tolerance` per channel from every label.
bool ReadLabelPng(const fs::path& path, int tolerance, cv::Mat1b& labels, std::string& error) {
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_COLOR);
  if (image.empty()) {
    error = "'" + path.string() + "' is no readable image";
    return false;
  }
  labels.create(image.rows, image.cols);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b bgr = image.at<cv::Vec3b>(y, x);
      int best = -1, best_distance = tolerance + 1;
      for (int l = 0; l < kLabels; ++l) {
        const int d = std::max({std::abs(kPalette[l].r - bgr[2]), std::abs(kPalette[l].g - bgr[1]),
                                std::abs(kPalette[l].b - bgr[0])});
        if (d < best_distance) {
          best = l;
          best_distance = d;
        }
      }
      if (best < 0) {
        error = "'" + path.string() + "' pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                ") has colour (" + std::to_string(bgr[2]) + "," + std::to_string(bgr[1]) + "," +
                std::to_string(bgr[0]) + "), which is no label colour (tolerance " +
                std::to_string(tolerance) + ")";
        return false;
      }
      labels(y, x) = static_cast<uchar>(best);
    }
  }
  return true;
}

std::vector<fs::path> PngsIn(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_regular_file() && ExtensionOf(entry.path()) == "png")
      files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

bool ApplyPartLabelOptions(const Cli& cli, pb::MeshHeader& header, std::string& error) {
  const int given =
      cli.args.Has("parts-property") + cli.args.Has("parts-colours") + cli.args.Has("parts-file");
  if (given > 1) {
    error = "give one of --parts-property, --parts-colours, --parts-file";
    return false;
  }
  if (cli.args.Has("parts-property")) {
    header.mutable_part_labels()->set_ply_property(cli.args.Get("parts-property"));
  } else if (cli.args.Has("parts-colours")) {
    pb::VertexColourLabels* colours = header.mutable_part_labels()->mutable_vertex_colours();
    if (cli.args.Has("colour-tolerance")) {
      try {
        colours->set_tolerance(std::stoi(cli.args.Get("colour-tolerance")));
      } catch (const std::exception&) {
        error = "--colour-tolerance needs an integer";
        return false;
      }
    }
  } else if (cli.args.Has("parts-file")) {
    std::string text;
    if (!ReadFile(cli.args.Get("parts-file"), text, error)) return false;
    header.mutable_part_labels()->set_label_file(text);
  }
  return true;
}

int ModelParts(Cli& cli) {
  if (cli.args.positional.size() < 3) return Usage("model parts needs NAME");
  const std::string name = cli.args.positional[2];
  pb::Model model;
  grpc::Status status = cli.client->GetModel(name, &model);
  if (!status.ok()) return Fail(cli, "model parts", status);
  json out = {{"name", name}, {"part_labels", PartCountsJson(model)}};
  if (model.part_labels_size() == 0) {
    return Fail(cli, "model parts",
                grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                             "model '" + name + "' has no part labels"));
  }
  if (cli.args.Has("out")) {
    pb::RenderModelRequest request;
    request.set_name(name);
    request.set_part_labels(true);
    try {
      request.set_pose_index(std::stoi(cli.args.Get("pose", "0")));
    } catch (const std::exception&) {
      return Usage("--pose needs an integer");
    }
    std::string png;
    status = cli.client->RenderModel(request, &png);
    if (!status.ok()) return Fail(cli, "model parts", status);
    if (!WriteBytes(cli.args.Get("out"), png)) {
      std::cerr << kProgram << ": cannot write '" << cli.args.Get("out") << "'\n";
      return 1;
    }
    out["out"] = cli.args.Get("out");
  }
  if (cli.json_output) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::printf("%s: %d vertices\n", name.c_str(), model.summary().vertex_count());
  for (const pb::PartLabelCount& c : model.part_labels()) {
    if (c.vertices() > 0) std::printf("  %-11s %8d\n", c.name().c_str(), c.vertices());
  }
  if (out.contains("out") && !cli.quiet) {
    std::fprintf(stderr, "wrote %s\n", out["out"].get<std::string>().c_str());
  }
  return 0;
}

int EvalSegmentation(Cli& cli) {
  if (cli.args.positional.size() < 4) return Usage("eval segmentation needs PRED_DIR GT_DIR");
  const fs::path pred_dir = cli.args.positional[2], gt_dir = cli.args.positional[3];
  int tolerance = 0;
  try {
    tolerance = std::stoi(cli.args.Get("tolerance", "0"));
  } catch (const std::exception&) {
    return Usage("--tolerance needs an integer");
  }
  auto fail = [&](const std::string& message) {
    return Fail(cli, "eval segmentation",
                grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message));
  };
  for (const fs::path& d : {pred_dir, gt_dir}) {
    if (!fs::is_directory(d)) return fail("'" + d.string() + "' is not a directory");
  }
  std::vector<long long> intersection(kLabels, 0), union_count(kLabels, 0);
  json missing = json::array();
  int images = 0;
  long long pixels = 0;
  std::string error;
  for (const fs::path& gt_path : PngsIn(gt_dir)) {
    const fs::path pred_path = pred_dir / gt_path.filename();
    if (!fs::exists(pred_path)) {
      missing.push_back(gt_path.filename().string());
      continue;
    }
    cv::Mat1b gt, pred;
    if (!ReadLabelPng(gt_path, tolerance, gt, error) ||
        !ReadLabelPng(pred_path, tolerance, pred, error)) {
      return fail(error);
    }
    if (gt.size() != pred.size()) {
      return fail("'" + gt_path.filename().string() + "' is " + std::to_string(gt.cols) + "x" +
                  std::to_string(gt.rows) + " in the ground truth but " +
                  std::to_string(pred.cols) + "x" + std::to_string(pred.rows) +
                  " in the prediction");
    }
    for (int y = 0; y < gt.rows; ++y) {
      for (int x = 0; x < gt.cols; ++x) {
        const int g = gt(y, x), p = pred(y, x);
        if (g == p) {
          ++intersection[g];
          ++union_count[g];
        } else {
          ++union_count[g];
          ++union_count[p];
        }
      }
    }
    ++images;
    pixels += static_cast<long long>(gt.total());
  }
  if (images == 0) {
    return fail("no PNG in '" + gt_dir.string() + "' has a namesake in '" + pred_dir.string() +
                "'");
  }
  // Over the labels present in either set; Background counts, as in the paper's Table 3 mean.
  json iou = json::object();
  double sum = 0;
  int present = 0;
  for (int l = 0; l < kLabels; ++l) {
    if (union_count[l] == 0) continue;
    const double value = static_cast<double>(intersection[l]) / union_count[l];
    iou[kPalette[l].name] = value;
    sum += value;
    ++present;
  }
  const double mean_iou = sum / present;
  if (cli.json_output) {
    std::cout << json{{"iou", iou},
                      {"mean_iou", mean_iou},
                      {"images", images},
                      {"pixels", pixels},
                      {"missing_predictions", missing}}
                     .dump(2)
              << "\n";
  } else {
    std::printf("%d images, %lld pixels\n", images, pixels);
    for (auto it = iou.begin(); it != iou.end(); ++it) {
      std::printf("  %-11s %.3f\n", it.key().c_str(), it.value().get<double>());
    }
    std::printf("  %-11s %.3f\n", "mean", mean_iou);
    if (!missing.empty())
      std::printf("  %zu ground-truth images had no prediction\n", missing.size());
  }
  return 0;
}

}  // namespace afford::ctl
