#pragma once
// Part-affordance labels on mesh vertices (paper 001): the ten labels, their names and palette,
// and their stored form. Reading them from mesh files is core/parts/part_label_import.h.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/mesh.h"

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

// Vertices per label, indexed by the label's value.
std::array<int, kPartLabelCount> CountPartLabels(const std::vector<PartLabel>& labels);

// Labels as stored (one byte per vertex) and back; INVALID_ARGUMENT for a byte above 9.
std::string PackPartLabels(const std::vector<PartLabel>& labels);
absl::StatusOr<std::vector<PartLabel>> UnpackPartLabels(std::string_view bytes);

}  // namespace afford
