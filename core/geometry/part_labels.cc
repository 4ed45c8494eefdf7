#include "core/geometry/part_labels.h"

#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace afford {
namespace {

struct LabelInfo {
  const char* name;
  Rgb colour;
};

// Paper 001, Table 2, in index order.
const std::array<LabelInfo, kPartLabelCount>& Labels() {
  static const std::array<LabelInfo, kPartLabelCount> kLabels = {{
      {"Background", {0, 0, 0}},
      {"Contain", {255, 255, 0}},
      {"Cut", {255, 0, 0}},
      {"Grasp", {0, 255, 0}},
      {"Pound", {160, 160, 160}},
      {"Scoop", {0, 255, 255}},
      {"Stick", {0, 150, 0}},
      {"Support", {255, 0, 255}},
      {"Wrap-grasp", {0, 0, 255}},
      {"None", {255, 255, 255}},
  }};
  return kLabels;
}

}  // namespace

const std::string& PartLabelName(PartLabel label) {
  static const std::array<std::string, kPartLabelCount> kNames = [] {
    std::array<std::string, kPartLabelCount> names;
    for (int i = 0; i < kPartLabelCount; ++i) names[i] = Labels()[i].name;
    return names;
  }();
  return kNames[static_cast<int>(label)];
}

Rgb PartLabelColour(PartLabel label) { return Labels()[static_cast<int>(label)].colour; }

std::optional<PartLabel> ParsePartLabel(std::string_view text) {
  std::string key;
  for (char c : text) {
    if (c != '-' && c != '_' && c != ' ') key.push_back(absl::ascii_tolower(c));
  }
  int index = 0;
  if (absl::SimpleAtoi(key, &index)) {
    if (index < 0 || index >= kPartLabelCount) return std::nullopt;
    return static_cast<PartLabel>(index);
  }
  for (int i = 0; i < kPartLabelCount; ++i) {
    std::string name;
    for (const char* c = Labels()[i].name; *c; ++c) {
      if (*c != '-') name.push_back(absl::ascii_tolower(*c));
    }
    if (name == key) return static_cast<PartLabel>(i);
  }
  return std::nullopt;
}

std::optional<PartLabel> PartLabelFromColour(Rgb colour, int tolerance) {
  std::optional<PartLabel> best;
  int best_distance = tolerance + 1;
  for (int i = 0; i < kPartLabelCount; ++i) {
    const Rgb c = Labels()[i].colour;
    const int d =
        std::max({std::abs(c.r - colour.r), std::abs(c.g - colour.g), std::abs(c.b - colour.b)});
    if (d < best_distance) {
      best_distance = d;
      best = static_cast<PartLabel>(i);
    }
  }
  return best;
}

std::array<int, kPartLabelCount> CountPartLabels(const std::vector<PartLabel>& labels) {
  std::array<int, kPartLabelCount> counts{};
  for (PartLabel l : labels) ++counts[static_cast<int>(l)];
  return counts;
}

std::string PackPartLabels(const std::vector<PartLabel>& labels) {
  std::string out(labels.size(), '\0');
  for (size_t i = 0; i < labels.size(); ++i) out[i] = static_cast<char>(labels[i]);
  return out;
}

absl::StatusOr<std::vector<PartLabel>> UnpackPartLabels(std::string_view bytes) {
  std::vector<PartLabel> labels(bytes.size());
  for (size_t i = 0; i < bytes.size(); ++i) {
    const auto v = static_cast<uint8_t>(bytes[i]);
    if (v >= kPartLabelCount) {
      return absl::InvalidArgumentError(
          absl::StrCat("stored part label ", int{v}, " at vertex ", i, " is out of range 0..9"));
    }
    labels[i] = static_cast<PartLabel>(v);
  }
  return labels;
}

}  // namespace afford
