#pragma once
// Everything the service derives from a mesh file at registration: the cleaned mesh, its mass
// properties, convex hull and stable poses.

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/convex_hull.h"
#include "core/geometry/mass_properties.h"
#include "core/geometry/mesh_io.h"
#include "core/stable_poses/stable_poses.h"

namespace afford {

struct ModelAnalysisOptions {
  MeshImportOptions import;
  StablePoseOptions stable_poses;
};

struct ModelAnalysis {
  ImportedMesh imported;
  BoundingBox bounding_box;
  MassProperties mass;
  double hull_volume_m3 = 0;
  StablePoseResult stable;
  std::vector<std::string> warnings;  // import warnings plus the open-surface fallback
};

// INVALID_ARGUMENT for any mesh ImportMesh or ComputeConvexHull rejects, and for a mesh with no
// stable pose at all.
absl::StatusOr<ModelAnalysis> AnalyzeModel(std::string_view mesh_bytes,
                                           const ModelAnalysisOptions& options);

// "+X", "-X", "+Y", "-Y", "+Z", "-Z" (case-insensitive) to a unit vector.
absl::StatusOr<Eigen::Vector3d> ParseUpAxis(std::string_view axis);

// "mm", "cm", "m", "in" to the factor that turns file units into metres.
absl::StatusOr<double> ParseUnits(std::string_view units);

// Lowercase hex SHA-256 of `bytes`.
std::string Sha256Hex(std::string_view bytes);

}  // namespace afford
