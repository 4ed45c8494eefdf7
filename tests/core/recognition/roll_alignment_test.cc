// The CRH roll alignment against PCL's CRHAlignment, which it replaces (PCL's leaks): the same
// poses, bit for bit, on histograms of real views and random ones.

#include <gtest/gtest.h>
#include <pcl/recognition/crh_alignment.h>

#include <random>

#include "core/recognition/coarse_alignment.h"

namespace afford::recognition_internal {
namespace {

std::vector<Eigen::Isometry3f> PclRollAlignments(const ViewSignature& mine,
                                                 const ViewSignature& theirs) {
  pcl::PointCloud<pcl::Histogram<90>> crh_scene(1, 1), crh_view(1, 1);
  std::copy(mine.roll_histogram.begin(), mine.roll_histogram.end(), crh_scene[0].histogram);
  std::copy(theirs.roll_histogram.begin(), theirs.roll_histogram.end(), crh_view[0].histogram);
  pcl::CRHAlignment<pcl::PointXYZ, 90> alignment;
  pcl::PointCloud<pcl::PointXYZ>::Ptr a(new pcl::PointCloud<pcl::PointXYZ>), b(a);
  alignment.setInputAndTargetView(a, b);
  Eigen::Vector3f c_scene = mine.centroid, c_view = theirs.centroid;
  alignment.setInputAndTargetCentroids(c_scene, c_view);
  alignment.align(crh_scene, crh_view);
  std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> rolls;
  alignment.getTransforms(rolls);
  std::vector<Eigen::Isometry3f> out;
  for (const Eigen::Matrix4f& r : rolls) out.emplace_back(Eigen::Matrix4f(r.inverse()));
  if (out.empty()) out.push_back(Eigen::Isometry3f(Eigen::Translation3f(c_scene - c_view)));
  return out;
}

TEST(RollAlignmentTest, GivesPclsPosesBitForBit) {
  std::mt19937 random(7);
  std::normal_distribution<float> noise(0, 1);
  std::uniform_real_distribution<float> place(-0.5f, 0.5f);
  int poses = 0;
  for (int trial = 0; trial < 500; ++trial) {
    ViewSignature mine, theirs;
    // A roll histogram and the same one turned by some bins, plus noise: what two views of one
    // object give.
    std::array<float, 90> roll{};
    for (float& v : roll) v = std::abs(noise(random));
    const int turn = static_cast<int>(random() % 90);
    std::array<float, 90> turned{};
    for (int i = 0; i < 90; ++i) turned[(i + turn) % 90] = roll[i] + 0.1f * noise(random);
    // Stored as their real FFTs (r0, r1, i1, ...), as CRH estimation leaves them.
    auto spectrum = [](const std::array<float, 90>& h) {
      std::array<float, 90> out{};
      out[0] = 0;
      for (float v : h) out[0] += v;
      for (int k = 1; 2 * k < 90; ++k) {
        double re = 0, im = 0;
        for (int n = 0; n < 90; ++n) {
          re += h[n] * std::cos(2 * M_PI * k * n / 90);
          im -= h[n] * std::sin(2 * M_PI * k * n / 90);
        }
        out[2 * k - 1] = static_cast<float>(re);
        out[2 * k] = static_cast<float>(im);
      }
      return out;
    };
    mine.roll_histogram = spectrum(roll);
    theirs.roll_histogram = trial % 5 == 0 ? spectrum(roll) : spectrum(turned);
    mine.centroid = {place(random), place(random), 0.6f + place(random)};
    theirs.centroid = {place(random), place(random), 0.6f + place(random)};
    const std::vector<Eigen::Isometry3f> ours = RollAlignments(mine, theirs);
    const std::vector<Eigen::Isometry3f> pcl = PclRollAlignments(mine, theirs);
    ASSERT_EQ(ours.size(), pcl.size()) << trial;
    for (size_t i = 0; i < ours.size(); ++i, ++poses) {
      ASSERT_TRUE((ours[i].matrix().array() == pcl[i].matrix().array()).all())
          << trial << "\n"
          << ours[i].matrix() << "\n"
          << pcl[i].matrix();
    }
  }
  EXPECT_GT(poses, 500);
}

}  // namespace
}  // namespace afford::recognition_internal
