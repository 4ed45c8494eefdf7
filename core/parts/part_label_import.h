#pragma once
// Per-vertex part labels that come with a mesh file: a PLY vertex property, vertex colours in
// the paper's palette, or a separate label file.

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"

namespace afford {

// Where a mesh file's per-vertex labels come from.
struct PartLabelSource {
  enum class Kind { kNone, kPlyProperty, kVertexColours, kLabelFile };
  Kind kind = Kind::kNone;
  std::string ply_property = "label";  // kPlyProperty: an integer vertex property (0..9)
  int colour_tolerance = 8;            // kVertexColours: per channel, 0..255
  std::string label_file;              // kLabelFile: one label per file vertex (name or 0..9)
};

// Labels of the vertices of `mesh` as ImportMesh made it from `mesh_bytes` (welded, scaled by
// `scale_to_m`): each vertex takes the label of the file vertex at its position. PLY (ASCII
// and binary) and OBJ carry labels; INVALID_ARGUMENT, saying what was expected, for another
// format, a missing property, a colour that is no label, a label file whose line count is
// not the file's vertex count, an unknown label name, or a vertex with no file vertex at its
// place (e.g. a file whose nodes move its vertices).
absl::StatusOr<std::vector<PartLabel>> ImportPartLabels(std::string_view mesh_bytes,
                                                        std::string_view format, double scale_to_m,
                                                        const TriangleMesh& mesh,
                                                        const PartLabelSource& source);

// Binary PLY as WritePlyBinary, with a `uchar label` vertex property.
std::string WriteLabelledPlyBinary(const TriangleMesh& mesh, const std::vector<PartLabel>& labels);

}  // namespace afford
