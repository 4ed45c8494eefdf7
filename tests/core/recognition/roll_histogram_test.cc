// The camera roll histogram against PCL's CRHEstimation, which it replaces (PCL's leaks an FFT
// plan a call): the same 90 floats, bit for bit, on random views.

#include "core/recognition/roll_histogram.h"

#include <gtest/gtest.h>
#include <pcl/features/crh.h>
#include <pcl/search/brute_force.h>

#include <random>

namespace afford::recognition_internal {
namespace {

std::array<float, 90> PclRollHistogram(const Cloud::Ptr& cloud, const Normals::Ptr& normals,
                                       const Eigen::Vector3f& centroid) {
  pcl::CRHEstimation<pcl::PointXYZ, pcl::Normal, pcl::Histogram<90>> crh;
  crh.setSearchMethod(std::make_shared<pcl::search::BruteForce<pcl::PointXYZ>>());
  crh.setInputCloud(cloud);
  crh.setInputNormals(normals);
  Eigen::Vector4f c(centroid.x(), centroid.y(), centroid.z(), 1);
  crh.setCentroid(c);
  pcl::PointCloud<pcl::Histogram<90>> out;
  crh.compute(out);
  std::array<float, 90> h{};
  EXPECT_EQ(out.size(), 1u);
  if (!out.empty()) std::copy(out[0].histogram, out[0].histogram + 90, h.begin());
  return h;
}

TEST(RollHistogramTest, GivesPclsHistogramBitForBit) {
  std::mt19937 random(11);
  std::normal_distribution<float> noise(0, 1);
  std::uniform_real_distribution<float> place(-0.6f, 0.6f);
  for (int trial = 0; trial < 300; ++trial) {
    // A patch of points in front of the camera with normals leaning towards it, as a view's.
    const Eigen::Vector3f centre =
        trial == 0 ? Eigen::Vector3f(0, 0, 0.8f)  // on the optical axis: no turn at all
                   : Eigen::Vector3f(place(random), place(random), 1.0f + place(random));
    const int n = 20 + static_cast<int>(random() % 800);
    Cloud::Ptr cloud(new Cloud);
    Normals::Ptr normals(new Normals);
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3f p =
          centre + 0.05f * Eigen::Vector3f(noise(random), noise(random), noise(random));
      Eigen::Vector3f normal(noise(random), noise(random), -std::abs(noise(random)) - 0.2f);
      normal.normalize();
      cloud->push_back({p.x(), p.y(), p.z()});
      normals->push_back(pcl::Normal(normal.x(), normal.y(), normal.z()));
      centroid += p;
    }
    centroid /= static_cast<float>(n);
    const std::array<float, 90> ours = CameraRollHistogram(*normals, centroid);
    const std::array<float, 90> pcl = PclRollHistogram(cloud, normals, centroid);
    for (int b = 0; b < 90; ++b) {
      ASSERT_EQ(ours[b], pcl[b]) << "trial " << trial << ", value " << b;
    }
    EXPECT_EQ(ours[0], 1.0f) << trial;  // the DC term, divided by itself
  }
}

}  // namespace
}  // namespace afford::recognition_internal
