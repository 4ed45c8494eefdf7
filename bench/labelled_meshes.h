#pragma once
// The shared labelled meshes for affordance evaluation: every model of DATA/meshes with its
// operator labels (DATA/labels/affordances.json) expanded onto its stable poses exactly as the
// server does, its category, its source (the manifest's creator; "YCB" for the YCB scans) and
// the descriptors of its training poses.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/affordance/affordance_learning.h"
#include "core/geometry/mesh.h"
#include "core/stable_poses/stable_poses.h"

namespace afford::bench {

struct LabelledMesh {
  std::string key, category, source;
  int faces = 0;
  int pose_count = 0;  // all stable poses; `poses` holds the selected ones
  // Per selected pose: its probability, normalised over the selected ones (a model weighs 1).
  std::vector<double> weight;
  std::vector<TrainingExample> poses;        // group: the model's index
  std::vector<int> pose_index;               // of each selected pose among the model's stable poses
  std::shared_ptr<const TriangleMesh> mesh;  // as imported
  std::shared_ptr<const StablePoseResult> stable;  // every stable pose
  // Computed evidence over every stable pose, one thread.
  double evidence_seconds = 0;
  std::string error;
};

// Loads on `threads` workers, printing progress on stderr. Fails (empty, `error` set) when the
// labels or manifests cannot be read; a mesh that cannot be analysed has its `error` set.
std::vector<LabelledMesh> LoadLabelledMeshes(const std::filesystem::path& data,
                                             const std::vector<PoseDescriptor>& descriptors,
                                             int threads, std::string* error);

// The procedural families (sim/procedural_families.h), `per_family` models of each from
// `seed`, labelled by construction; source "procedural", category the family.
std::vector<LabelledMesh> MakeProceduralMeshes(int per_family, uint64_t seed,
                                               const std::vector<PoseDescriptor>& descriptors,
                                               int threads);

}  // namespace afford::bench
