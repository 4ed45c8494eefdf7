#pragma once
// Procedural object families with random proportions and their affordance labels by
// construction: extra training data (a flag turns it on) and a test of the computed evidence
// on shapes nobody tuned on. Meshes are in metres, +Z up, resting on z = 0.
//
// Labels follow ../shared/data/labels/affordances.json's rules (upright, upside_down, side,
// any, never; unstable is always "computed"). Bottles are modelled uncapped, so that what
// their surface holds matches their label.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"

namespace afford {

// "cup", "mug", "bowl", "glass", "bottle", "can", "box", "ball", "chair", "stool", "table",
// "bench".
const std::vector<std::string>& ProceduralFamilies();

struct ProceduralModel {
  std::string name;      // family_index, e.g. "mug_3"
  std::string category;  // the family
  TriangleMesh mesh;
  // Per affordance (core order: rollable, containment, liquid-containment, unstable,
  // stackable-onto, sittable), the label rules.
  std::array<std::vector<std::string>, 6> rules;
};

// `count` models of `family` from `seed` (the same seed gives the same models). An unknown
// family gives none.
std::vector<ProceduralModel> MakeProceduralFamily(const std::string& family, int count,
                                                  uint64_t seed);

}  // namespace afford
