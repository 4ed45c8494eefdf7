#pragma once
// What a mesh file says about each of its vertices beyond the geometry ImportMesh reads:
// an integer property (part labels) and colours, matched to the imported mesh's vertices.

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"

namespace afford {

// A mesh file's vertices in file order.
struct FileVertices {
  std::vector<Eigen::Vector3d> positions;
  std::vector<int> property;  // the integer property asked for, if the file has it
  std::vector<Rgb> colours;   // if the file has vertex colours
};

// The vertex element of a PLY file (ASCII or binary): positions, the integer property
// `integer_property` (none when empty) and colours (`red`/`green`/`blue`, 0..255 or 0..1 as
// floats). INVALID_ARGUMENT, saying what is wrong, for a header or body it cannot read.
absl::StatusOr<FileVertices> ReadPlyVertices(std::string_view bytes,
                                             const std::string& integer_property);

// The `v x y z [r g b]` lines of an OBJ file (colours in 0..1, the common extension); colours
// only when every vertex has one.
FileVertices ReadObjVertices(std::string_view bytes);

// For each vertex of `mesh` (ImportMesh of the file: welded, renumbered, scaled by
// `scale_to_m`), the file vertex at its position. INVALID_ARGUMENT for a vertex with no file
// vertex at its place (e.g. a file whose nodes move its vertices).
absl::StatusOr<std::vector<int>> MatchFileVertices(const std::vector<Eigen::Vector3d>& positions,
                                                   double scale_to_m, const TriangleMesh& mesh);

}  // namespace afford
