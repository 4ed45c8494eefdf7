#pragma once
// Matching a frame's view signatures against the catalogue of every model's views: the k
// nearest by L1 histogram distance, and the nearest views of other models.

#include <cstddef>
#include <vector>

#include "core/recognition/model_views.h"
#include "core/recognition/view_descriptors.h"

namespace afford {

// A catalogue signature near a frame's:
// models[model].views->views[view].signatures[kind][signature].
struct Neighbour {
  int model, view, signature;
  double distance;  // L1 between the histograms
};

struct SignatureMatches {
  std::vector<Neighbour> nearest;  // the k nearest, nearest first
  // The `models_listed` models with the nearest views, each with its nearest view, nearest
  // first; only those within `model_distance_ratio` times the nearest distance of all.
  std::vector<Neighbour> nearest_of_model;
};

// For each of a frame's signatures (of descriptor `kind`), its k nearest catalogue signatures
// and nearest models, in one pass over the catalogue. Exact (ties in any order): the same
// answers as comparing every histogram, but a catalogue signature whose pooled distance
// already rules it out is skipped, and a distance is given up once it passes what could still
// count.
std::vector<SignatureMatches> MatchSignatures(const std::vector<const ViewSignature*>& mine,
                                              const std::vector<RecognitionModel>& models, int kind,
                                              size_t k, size_t models_listed,
                                              double model_distance_ratio);

}  // namespace afford
