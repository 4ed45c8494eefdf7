#pragma once
// Registered meshes with their part labels, imported once and kept in memory for label
// rendering and pose refinement (importing a scan per request would cost more than the
// request). Entries are checked against the stored mesh hash, so a replaced model is
// re-imported. Thread-safe.

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"
#include "storage/model_store.h"

namespace afford {

struct StoredMesh {
  int64_t model_id = 0;
  std::string name;
  std::string mesh_sha256;
  TriangleMesh mesh;                   // model frame, metres, as registration imported it
  std::vector<PartLabel> part_labels;  // one per vertex; empty: none
};

// Imports a stored model's mesh as registration did. DATA_LOSS when it no longer imports.
absl::StatusOr<TriangleMesh> ImportStoredMesh(const storage::ModelRecord& model);

// The colour of each vertex of a stored model's `mesh` (ImportStoredMesh) as its file gives
// it, when those are its surface's colours: empty when the file has none or they cannot be
// matched, and when they are its part labels (a part-labelled model whose every vertex colour
// is a colour of the labels' palette).
std::vector<Rgb> SurfaceColours(const storage::ModelRecord& model, const TriangleMesh& mesh);

class ModelMeshes {
 public:
  explicit ModelMeshes(storage::ModelStore* store) : store_(store) {}

  // NOT_FOUND for an unknown model; DATA_LOSS for a stored mesh or label list that is broken.
  absl::StatusOr<std::shared_ptr<const StoredMesh>> Get(const std::string& name);

 private:
  storage::ModelStore* store_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const StoredMesh>> cache_;
};

}  // namespace afford
