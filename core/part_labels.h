#pragma once
// Part-affordance labels on mesh vertices (paper 001): the ten labels and their palette, and
// reading per-vertex labels that come with a mesh file (a PLY vertex property, vertex colours
// in the palette, or a separate label file).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh.h"

namespace afford {

// Index values are what label index images hold: 0 is Background (nothing drawn).
enum class PartLabel : uint8_t {
  kBackground = 0,
  kContain = 1,
  kCut = 2,
  kGrasp = 3,
  kPound = 4,
  kScoop = 5,
  kStick = 6,
  kSupport = 7,
  kWrapGrasp = 8,
  kNone = 9,
};
inline constexpr int kPartLabelCount = 10;

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
};

// "Background", "Contain", ..., "Wrap-grasp", "None": the paper's names.
const std::string& PartLabelName(PartLabel label);
// The paper's colour (Table 2).
Rgb PartLabelColour(PartLabel label);
// Case-insensitive; accepts "wrap-grasp", "wrap_grasp", "wrapgrasp", and the index 0..9.
std::optional<PartLabel> ParsePartLabel(std::string_view text);
// The label whose colour is within `tolerance` (per channel) of `colour`, if any.
std::optional<PartLabel> PartLabelFromColour(Rgb colour, int tolerance);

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
                                                        std::string_view format,
                                                        double scale_to_m,
                                                        const TriangleMesh& mesh,
                                                        const PartLabelSource& source);

// Vertices per label, indexed by the label's value.
std::array<int, kPartLabelCount> CountPartLabels(const std::vector<PartLabel>& labels);

// Binary PLY as WritePlyBinary, with a `uchar label` vertex property.
std::string WriteLabelledPlyBinary(const TriangleMesh& mesh, const std::vector<PartLabel>& labels);

// Labels as stored (one byte per vertex) and back; INVALID_ARGUMENT for a byte above 9.
std::string PackPartLabels(const std::vector<PartLabel>& labels);
absl::StatusOr<std::vector<PartLabel>> UnpackPartLabels(std::string_view bytes);

}  // namespace afford
