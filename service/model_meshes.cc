#include "service/model_meshes.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/geometry/mesh_colours.h"
#include "core/geometry/mesh_io.h"

namespace afford {

absl::StatusOr<TriangleMesh> ImportStoredMesh(const storage::ModelRecord& model) {
  MeshImportOptions import;
  import.format = model.mesh_format;
  import.scale_to_m = model.scale_to_m;
  absl::StatusOr<ImportedMesh> mesh = ImportMesh(model.mesh_bytes, import);
  if (!mesh.ok()) {
    return absl::DataLossError(absl::StrCat("stored mesh of '", model.name,
                                            "' no longer imports: ", mesh.status().message()));
  }
  return std::move(mesh->mesh);
}

std::vector<Rgb> SurfaceColours(const storage::ModelRecord& model, const TriangleMesh& mesh) {
  absl::StatusOr<std::vector<Rgb>> colours =
      VertexColours(model.mesh_bytes, model.mesh_format, model.scale_to_m, mesh);
  if (!colours.ok() || colours->empty()) return {};
  if (!model.part_labels.empty()) {
    constexpr int kPaletteTolerance = 8;  // PartLabelSource's default
    const bool all_labels = std::all_of(colours->begin(), colours->end(), [](const Rgb& c) {
      return PartLabelFromColour(c, kPaletteTolerance).has_value();
    });
    if (all_labels) return {};
  }
  return *std::move(colours);
}

absl::StatusOr<std::shared_ptr<const StoredMesh>> ModelMeshes::Get(const std::string& name) {
  // Hash check without the mesh bytes: cheap next to an import.
  ASSIGN_OR_RETURN(storage::ModelRecord summary, store_->GetModel(name, /*with_mesh=*/false));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = cache_.find(name);
    if (it != cache_.end() && it->second->mesh_sha256 == summary.mesh_sha256) return it->second;
  }
  ASSIGN_OR_RETURN(storage::ModelRecord model, store_->GetModel(name, /*with_mesh=*/true));
  auto entry = std::make_shared<StoredMesh>();
  entry->model_id = model.id;
  entry->name = model.name;
  entry->mesh_sha256 = model.mesh_sha256;
  ASSIGN_OR_RETURN(entry->mesh, ImportStoredMesh(model));
  absl::StatusOr<std::vector<PartLabel>> labels = UnpackPartLabels(model.part_labels);
  if (!labels.ok()) return absl::DataLossError(labels.status().message());
  if (!labels->empty() && labels->size() != entry->mesh.vertices.size()) {
    return absl::DataLossError(absl::StrCat("model '", name, "' has ", labels->size(),
                                            " part labels for ", entry->mesh.vertices.size(),
                                            " vertices"));
  }
  entry->part_labels = *std::move(labels);
  std::lock_guard<std::mutex> lock(mutex_);
  cache_[name] = entry;
  return std::shared_ptr<const StoredMesh>(entry);
}

}  // namespace afford
