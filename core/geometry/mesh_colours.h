#pragma once
// The colours of a mesh file's surface, per vertex of the mesh ImportMesh made of it.

#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"

namespace afford {

// The colour of each vertex of `mesh` (ImportMesh of `mesh_bytes`: welded, scaled by
// `scale_to_m`) as the file gives it:
// - PLY and OBJ: vertex colours (PLY `red`/`green`/`blue`, OBJ `v x y z r g b`);
// - glTF and GLB: a vertex's COLOR_0, else its material's base colour texture (embedded PNG or
//   JPEG, at most 8192 px a side) sampled at its TEXCOORD_0, each times the base colour factor;
//   else that factor alone, where a material sets one.
// Empty when the file says nothing of colour (or only some of its meshes do), or is of another
// format. INVALID_ARGUMENT when the file's vertices cannot be matched to the mesh's.
absl::StatusOr<std::vector<Rgb>> VertexColours(std::string_view mesh_bytes, std::string_view format,
                                               double scale_to_m, const TriangleMesh& mesh);

}  // namespace afford
