#pragma once
// An OBJ file's material colours, baked into its vertices.
//
// The service reads a mesh's colours from its file alone (mesh_colours.h). An OBJ's colours
// live beside it: in its material library (`mtllib`, an MTL file) and the texture images the
// library names (`map_Kd`), which an upload of the OBJ alone leaves behind (the YCB meshes come
// so: textured.obj, textured.mtl, texture_map.png). BakeObjMaterialColours writes them into the
// OBJ as vertex colours (`v x y z r g b`), as Blender's or MeshLab's "texture to vertex
// colours" does: each vertex gets the mean, over the face corners that use it, of its face's
// material colour at that corner — the diffuse texture at the corner's texture coordinates
// times the diffuse colour Kd, or Kd alone where the material has no texture. Every other
// line is kept as it is, but `mtllib`, which is commented out: the file no longer needs it.
// The vertices keep their order, so a part-label file of one label per vertex still fits.

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace afford {

// A material less opaque than this (`d`, or 1 - `Tr`, in its library) has no colour of its own
// that a camera sees: a glass shows what stands behind it.
inline constexpr double kMinOpacity = 0.95;

struct BakedObjColours {
  std::string obj;                 // the OBJ, its vertices coloured
  int coloured_vertices = 0;       // vertices some face uses (the others are white)
  std::vector<std::string> files;  // the material libraries and textures read, as named
};

// A file the OBJ names, by its path relative to the OBJ's folder; none when it cannot be read.
using ObjSideFileReader = std::function<std::optional<std::string>(const std::string& path)>;

// None when there is nothing to bake: the OBJ names no material library, or every vertex has
// a colour already. NOT_FOUND when a library or texture it names cannot be read;
// INVALID_ARGUMENT when a texture does not decode (PNG or JPEG, at most 8192 px a side), a face
// uses a material no library defines or a transparent one, or a face has no colour from its
// material (none named, or one with neither Kd nor map_Kd) — each saying which.
absl::StatusOr<std::optional<BakedObjColours>> BakeObjMaterialColours(
    std::string_view obj, const ObjSideFileReader& read_side_file);

}  // namespace afford
