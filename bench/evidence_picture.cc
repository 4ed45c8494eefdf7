// Draws what the computed evidence measured (core/affordance/computed_evidence.h) for a mesh
// in its most probable stable poses: per pose, the vertical cross-section through the middle
// of the fill grid — walls dark, poured water blue, where only the small ball is held orange —
// and the six probabilities of "available".
//
// Usage: evidence_picture MESH --out FILE.png [--scale S] [--poses N]

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>

#include "core/affordance/computed_evidence.h"
#include "core/affordance/fill.h"
#include "core/geometry/convex_hull.h"
#include "core/stable_poses/model_analysis.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: evidence_picture MESH --out FILE.png [--scale S] [--poses N]\n");
    return 2;
  }
  std::string out = "evidence.png";
  double scale = 1;
  int poses = 3;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--out") out = argv[i + 1];
    if (flag == "--scale") scale = std::atof(argv[i + 1]);
    if (flag == "--poses") poses = std::max(1, std::atoi(argv[i + 1]));
  }
  const std::string path = argv[1];
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  afford::ModelAnalysisOptions options;
  options.import.format = path.substr(path.find_last_of('.') + 1);
  options.import.scale_to_m = scale;
  auto analysis = afford::AnalyzeModel(bytes.str(), options);
  if (!analysis.ok()) {
    std::fprintf(stderr, "%s\n", std::string(analysis.status().message()).c_str());
    return 1;
  }
  const afford::TriangleMesh& mesh = analysis->imported.mesh;
  const auto hull = afford::ComputeConvexHull(mesh.vertices);
  if (!hull.ok()) return 1;
  const afford::EvidenceOptions evidence_options;
  const int panel = 320, caption = 130;
  poses = std::min<int>(poses, static_cast<int>(analysis->stable.poses.size()));
  cv::Mat img(panel + caption, panel * poses, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int k = 0; k < poses; ++k) {
    const afford::StablePose& pose = analysis->stable.poses[k];
    const Eigen::Matrix4d t = pose.table_from_model.matrix();
    std::vector<Eigen::Vector3d> vertices;
    for (const Eigen::Vector3d& v : mesh.vertices) {
      vertices.push_back(t.topLeftCorner<3, 3>() * v + t.topRightCorner<3, 1>());
    }
    const double longest = afford::ComputeBoundingBox(vertices).Extent().maxCoeff();
    const double h = longest / evidence_options.voxels_along_longest;
    afford::VoxelGrid grid(vertices, h);
    grid.AddMesh(vertices, mesh.faces);
    const afford::PourResult water = afford::Pour(grid, grid.wall(), 1);
    const afford::PourResult balls =
        afford::Pour(grid, grid.GrownWall(evidence_options.small_object_diameter_m / 2), 1);
    const int y = grid.ny() / 2;
    const double px = static_cast<double>(panel - 20) / std::max(grid.nx(), grid.nz());
    for (int z = 0; z < grid.nz(); ++z) {
      for (int x = 0; x < grid.nx(); ++x) {
        const int i = grid.Index(x, y, z);
        cv::Scalar colour;
        if (grid.wall()[i]) {
          colour = {70, 70, 70};
        } else if (water.spill_level[i] > z) {
          colour = {230, 140, 40};  // blue (BGR)
        } else if (balls.spill_level[i] > z) {
          colour = {40, 150, 250};  // orange
        } else {
          continue;
        }
        const cv::Point a(k * panel + 10 + static_cast<int>(x * px),
                          panel - 10 - static_cast<int>((z + 1) * px));
        cv::rectangle(
            img, a,
            a + cv::Point(std::max(1, static_cast<int>(px)), std::max(1, static_cast<int>(px))),
            colour, cv::FILLED);
      }
    }
    cv::line(img, {k * panel + 5, panel - 10}, {(k + 1) * panel - 5, panel - 10}, {0, 0, 0}, 2);
    const afford::PoseEvidence e = afford::ComputePoseEvidence(
        mesh, hull->mesh.vertices, analysis->mass.center_of_mass, t, evidence_options);
    char line[96];
    std::snprintf(line, sizeof(line), "pose %d  (probability %.2f)", k, pose.probability);
    cv::putText(img, line, {k * panel + 10, panel + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0},
                1, cv::LINE_AA);
    for (int a = 0; a < afford::kAffordanceCount; ++a) {
      const double p = e.available_probability[a];
      std::snprintf(line, sizeof(line), "%-19s %.2f",
                    afford::AffordanceName(static_cast<afford::Affordance>(a)).c_str(), p);
      cv::putText(img, line, {k * panel + 10, panel + 36 + 16 * a}, cv::FONT_HERSHEY_SIMPLEX, 0.42,
                  p >= 0.5 ? cv::Scalar(0, 120, 0) : cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
    }
  }
  cv::imwrite(out, img);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
