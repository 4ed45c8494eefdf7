// Table-top segmentation on real Kinect frames: the mOSD scenes, whose every point carries a
// label (table parts 1-9, object k's parts 10(k+1) .. 10(k+1)+9). Skips when the data folder
// is absent.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "core/frames/depth_frame.h"
#include "core/recognition/convex_parts.h"
#include "core/recognition/segmentation.h"
#include "tests/testing/shared_data.h"

namespace afford {
namespace {

namespace fs = std::filesystem;

struct LabelledScene {
  OrganizedCloud cloud;
  std::vector<uint32_t> labels;
};

bool LoadMosd(const fs::path& path, LabelledScene& scene) {
  pcl::PointCloud<pcl::PointXYZRGBL> pcd;
  if (pcl::io::loadPCDFile(path.string(), pcd) != 0 || pcd.height <= 1) return false;
  scene.cloud.width_px = static_cast<int>(pcd.width);
  scene.cloud.height_px = static_cast<int>(pcd.height);
  for (const auto& p : pcd.points) {
    scene.cloud.points.emplace_back(p.x, p.y, p.z);
    scene.labels.push_back(p.label);
  }
  return true;
}

// mOSD labels disjoint parts of one object separately (a model-free method cannot know they
// belong together), so segmentation is scored the way that allows: every part that rises
// above the table's band should fall into one cluster (completeness), and every cluster
// should hold one object (purity). Parts lying within the band (a lid flat on the table)
// cannot be told from the table by height and are not scored.
struct SceneScore {
  double plane_precision = 0, plane_recall = 0;
  std::map<uint32_t, double> part_completeness;  // part label -> share in its main cluster
  std::vector<double> cluster_purity;            // share of the cluster's main object
};

SceneScore Score(const LabelledScene& scene, const SceneSegmentation& seg, double min_height_m) {
  SceneScore s;
  int plane_tp = 0, plane_pred = 0, plane_truth = 0;
  std::map<uint32_t, std::map<int, int>> part_clusters;  // part -> cluster -> pixels
  std::map<uint32_t, int> part_above;
  std::vector<std::map<uint32_t, int>> cluster_objects(seg.clusters.size());
  for (size_t i = 0; i < scene.labels.size(); ++i) {
    const uint32_t truth = scene.labels[i];
    const int predicted = seg.labels[i];
    const bool truth_table = truth >= 1 && truth <= 9;
    plane_truth += truth_table;
    plane_pred += predicted == 0;
    plane_tp += truth_table && predicted == 0;
    if (predicted > 0) ++cluster_objects[predicted - 1][truth >= 10 ? truth / 10 : 0];
    if (truth >= 10 && seg.plane.SignedDistance(scene.cloud.points[i]) >= min_height_m) {
      ++part_above[truth];
      ++part_clusters[truth][predicted];
    }
  }
  s.plane_precision = plane_pred ? static_cast<double>(plane_tp) / plane_pred : 0;
  s.plane_recall = plane_truth ? static_cast<double>(plane_tp) / plane_truth : 0;
  for (const auto& [part, above] : part_above) {
    if (above < 300) continue;
    int best = 0;
    for (const auto& [cluster, n] : part_clusters[part]) {
      if (cluster > 0) best = std::max(best, n);
    }
    s.part_completeness[part] = static_cast<double>(best) / above;
  }
  for (const auto& objects : cluster_objects) {
    int total = 0, best = 0;
    for (const auto& [object, n] : objects) {
      total += n;
      if (object > 0) best = std::max(best, n);
    }
    s.cluster_purity.push_back(total ? static_cast<double>(best) / total : 0);
  }
  return s;
}

SceneScore SegmentAndScore(const std::string& name, bool* ok) {
  *ok = false;
  const fs::path file = afford::testing::SharedDataDir() / "scenes" / "mosd" / (name + ".pcd");
  LabelledScene scene;
  if (!fs::exists(file) || !LoadMosd(file, scene)) return {};
  const SegmentationOptions options;
  auto seg = SegmentScene(scene.cloud, options);
  EXPECT_TRUE(seg.ok()) << seg.status();
  if (!seg.ok()) return {};
  *ok = true;
  const SceneScore s = Score(scene, *seg, options.min_height_m);
  std::printf("%s: plane precision %.3f recall %.3f; part completeness", name.c_str(),
              s.plane_precision, s.plane_recall);
  for (const auto& [part, c] : s.part_completeness) std::printf(" %u:%.3f", part, c);
  std::printf("; cluster purity");
  for (double p : s.cluster_purity) std::printf(" %.3f", p);
  std::printf("\n");
  return s;
}

class MosdTest : public ::testing::TestWithParam<const char*> {};

// The cylindric-object scenes: the table and each object separate cleanly.
TEST_P(MosdTest, TableAndObjectsAreSegmented) {
  bool ok = false;
  const SceneScore s = SegmentAndScore(GetParam(), &ok);
  ASSERT_TRUE(ok) << "no mOSD scene " << GetParam() << " (set AFFORD_SHARED_DATA)";
  EXPECT_GE(s.plane_precision, 0.97);
  EXPECT_GE(s.plane_recall, 0.97);
  EXPECT_GE(s.part_completeness.size(), 3u);
  for (const auto& [part, c] : s.part_completeness) EXPECT_GE(c, 0.95) << "part " << part;
  for (double p : s.cluster_purity) EXPECT_GE(p, 0.95);
}

INSTANTIATE_TEST_SUITE_P(CylindricObjects, MosdTest,
                         ::testing::Values("learn33", "learn37", "learn43"));

// Three boxes stacked on each other touch: one cluster holds the stack, which a model-free
// segmentation cannot split (recognition does that). The table still separates.
TEST(MosdStackTest, StackedBoxesFormOneCluster) {
  bool ok = false;
  const SceneScore s = SegmentAndScore("test16", &ok);
  ASSERT_TRUE(ok) << "no mOSD scene test16 (set AFFORD_SHARED_DATA)";
  EXPECT_GE(s.plane_precision, 0.97);
  EXPECT_GE(s.plane_recall, 0.97);
  ASSERT_EQ(s.cluster_purity.size(), 1u);
  EXPECT_LT(s.cluster_purity[0], 0.6);  // three objects in one cluster
  for (const auto& [part, c] : s.part_completeness) EXPECT_GE(c, 0.95) << "part " << part;
}

// A PoseCNN frame (a real RealSense-like frame of YCB objects, 16-bit PNG, 10000 per metre)
// as a cloud.
bool LoadPoseCnn(int index, OrganizedCloud& cloud) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d-depth.png", index);
  std::ifstream in(afford::testing::SharedDataDir() / "scenes" / "posecnn" / name,
                   std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  EncodedDepthFrame frame;
  frame.camera = {640, 480, 1066.778, 1067.487, 312.9869, 241.3109, {}};
  frame.encoding = DepthEncoding::kPng16;
  frame.depth_units_per_m = 10000;
  frame.data = bytes;
  const absl::StatusOr<DepthImage> depth = DecodeDepthFrame(frame);
  if (!depth.ok()) return false;
  cloud = BackProject(*depth, frame.camera);
  return true;
}

// The convex parts of a real cluster are the same however the heap lies: each cluster of the
// PoseCNN frames cut ten times, with memory of other sizes taken in between. (PCL's LCCP joins
// small segments in the order of pointers.)
TEST(ConvexPartsOfRealFramesTest, AClusterIsCutTheSameEveryTime) {
  int cut = 0;
  for (int index = 1; index <= 5; ++index) {
    OrganizedCloud cloud;
    ASSERT_TRUE(LoadPoseCnn(index, cloud))
        << "no PoseCNN frame " << index << " (set AFFORD_SHARED_DATA)";
    const auto seg = SegmentScene(cloud);
    ASSERT_TRUE(seg.ok()) << seg.status();
    for (const std::vector<int>& cluster : seg->clusters) {
      const auto first = recognition_internal::ConvexParts(cloud, cluster, {});
      cut += first.size() > 1 ? 1 : 0;
      std::vector<std::vector<char>> taken;
      for (int again = 1; again < 10; ++again) {
        taken.emplace_back(static_cast<size_t>(again) * 4099);
        EXPECT_EQ(recognition_internal::ConvexParts(cloud, cluster, {}), first)
            << "frame " << index << ", cluster of " << cluster.size() << " points, try " << again;
      }
    }
  }
  EXPECT_GE(cut, 3);  // clusters that fall apart, whose cut could move
}

}  // namespace
}  // namespace afford
