#include "core/recognition/matching.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace afford {
namespace {

// A smooth random histogram (neighbouring bins alike, as CVFH's are), 308 bins.
std::vector<float> SmoothHistogram(std::mt19937& rng) {
  std::normal_distribution<float> step(0.0f, 1.5f);
  std::vector<float> h(308);
  float level = 5;
  for (float& bin : h) {
    level = std::clamp(level + step(rng), 0.0f, 20.0f);
    bin = level;
  }
  return h;
}

TEST(MatchSignaturesTest, SameNeighboursAsComparingEveryHistogram) {
  std::mt19937 rng(7);
  const int kind = static_cast<int>(ViewDescriptor::kCvfh);
  std::vector<ModelViews> catalogue(30);
  for (size_t m = 0; m < catalogue.size(); ++m) {
    for (int v = 0; v < 40; ++v) {
      ModelView view;
      for (int s = 0; s < 1 + v % 3; ++s) {
        ViewSignature signature;
        signature.histogram = SmoothHistogram(rng);
        view.signatures[kind].push_back(std::move(signature));
      }
      catalogue[m].views.push_back(std::move(view));
    }
    // Half the models as a caller may build them, without the pooled index.
    if (m % 2 == 0) IndexModelViews(catalogue[m]);
  }
  std::vector<RecognitionModel> models;
  for (const ModelViews& views : catalogue) models.push_back({&views, {}, {}});
  // Queries near catalogue signatures (noisy copies: the bounds are tight there) and far ones.
  std::vector<ViewSignature> queries;
  std::normal_distribution<float> noise(0.0f, 0.4f);
  for (int q = 0; q < 12; ++q) {
    ViewSignature query;
    if (q % 3 == 2) {
      query.histogram = SmoothHistogram(rng);
    } else {
      query.histogram = catalogue[(q * 7) % 30].views[q].signatures[kind][0].histogram;
      for (float& bin : query.histogram) bin = std::max(0.0f, bin + noise(rng));
    }
    queries.push_back(std::move(query));
  }
  std::vector<const ViewSignature*> mine;
  for (const ViewSignature& q : queries) mine.push_back(&q);
  // As recognition asks (k = 5, 4 other models, within twice the nearest distance), with a
  // ratio that lets every model in, so that the list's length is what limits it, and with no
  // model listed (only the k nearest asked for).
  struct Asked {
    size_t k, models_listed;
    double ratio;
  };
  for (const Asked& asked : {Asked{5, 9, 2.0}, Asked{3, 6, 100.0}, Asked{4, 0, 2.0}}) {
    const size_t k = asked.k, models_listed = asked.models_listed;
    const double ratio = asked.ratio;
    const std::vector<SignatureMatches> matched =
        MatchSignatures(mine, models, kind, k, models_listed, ratio);
    ASSERT_EQ(matched.size(), queries.size());
    for (size_t q = 0; q < queries.size(); ++q) {
      std::vector<Neighbour> every, of_model(models.size(), {-1, -1, -1, 1e30});
      for (size_t m = 0; m < models.size(); ++m) {
        for (size_t v = 0; v < catalogue[m].views.size(); ++v) {
          const std::vector<ViewSignature>& theirs = catalogue[m].views[v].signatures[kind];
          for (size_t s = 0; s < theirs.size(); ++s) {
            double d = 0;
            for (size_t i = 0; i < 308; ++i)
              d += std::abs(queries[q].histogram[i] - theirs[s].histogram[i]);
            every.push_back({static_cast<int>(m), static_cast<int>(v), static_cast<int>(s), d});
            if (d < of_model[m].distance) of_model[m] = every.back();
          }
        }
      }
      auto nearer = [](const Neighbour& a, const Neighbour& b) { return a.distance < b.distance; };
      std::sort(every.begin(), every.end(), nearer);
      ASSERT_EQ(matched[q].nearest.size(), k);
      for (size_t i = 0; i < k; ++i) {
        EXPECT_EQ(matched[q].nearest[i].model, every[i].model) << "query " << q << " rank " << i;
        EXPECT_EQ(matched[q].nearest[i].view, every[i].view) << "query " << q << " rank " << i;
        EXPECT_EQ(matched[q].nearest[i].signature, every[i].signature)
            << "query " << q << " rank " << i;
        EXPECT_NEAR(matched[q].nearest[i].distance, every[i].distance, 1e-3 * every[i].distance);
      }
      // The nearest models within the ratio of the nearest, each with its nearest view.
      std::vector<Neighbour> within;
      for (const Neighbour& n : of_model) {
        if (n.distance <= ratio * every[0].distance) within.push_back(n);
      }
      std::sort(within.begin(), within.end(), nearer);
      if (within.size() > models_listed) within.resize(models_listed);
      ASSERT_EQ(matched[q].nearest_of_model.size(), within.size()) << "query " << q;
      for (size_t i = 0; i < within.size(); ++i) {
        EXPECT_EQ(matched[q].nearest_of_model[i].model, within[i].model) << "query " << q;
        EXPECT_EQ(matched[q].nearest_of_model[i].view, within[i].view) << "query " << q;
        EXPECT_EQ(matched[q].nearest_of_model[i].signature, within[i].signature) << "query " << q;
      }
    }
  }
}

}  // namespace
}  // namespace afford
