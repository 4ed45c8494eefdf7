#pragma once
// Reading meshes from the bytes of a file (OBJ, PLY, STL, OFF, glTF/GLB) and writing PLY.

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"

namespace afford {

struct MeshImportOptions {
  // File extension without the dot, case-insensitive: obj, ply, stl, off, glb, gltf.
  std::string format;
  // File coordinates times this give metres.
  double scale_to_m = 1.0;
  // Limits that reject absurd input before the pipeline spends time on it.
  size_t max_faces = 20'000'000;
  size_t max_vertices = 20'000'000;
  double max_extent_m = 50.0;  // largest bounding-box side after scaling
  double min_extent_m = 1e-3;  // smallest bounding-box diagonal after scaling
};

struct ImportedMesh {
  TriangleMesh mesh;           // metres, welded, degenerate faces dropped
  int input_triangles = 0;     // after triangulating polygons
  int skipped_primitives = 0;  // lines and points in the file, ignored
  CleanupReport cleanup;
  std::vector<std::string> warnings;
};

// The formats ImportMesh accepts, for messages and help texts.
const std::vector<std::string>& SupportedMeshFormats();

// Parses and validates a mesh. INVALID_ARGUMENT, with a message saying what was wrong and what
// is accepted, for: empty input, unsupported format, a file the parser rejects, no triangles,
// NaN/Inf coordinates, out-of-range indices, no area left after dropping degenerate faces,
// and absurd sizes. Polygons are triangulated; lines and points are skipped and reported.
absl::StatusOr<ImportedMesh> ImportMesh(std::string_view bytes, const MeshImportOptions& options);

// Binary little-endian PLY with float vertices and int face indices; with `vertex_labels`
// (one byte per vertex) also a `uchar label` vertex property.
std::string WritePlyBinary(const TriangleMesh& mesh, std::string_view vertex_labels = {});

}  // namespace afford
