#include "core/parts/part_label_import.h"

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/base/status_macros.h"
#include "core/geometry/file_vertices.h"
#include "core/geometry/mesh_io.h"

namespace afford {
namespace {

std::string LabelList() {
  std::string out;
  for (int i = 0; i < kPartLabelCount; ++i) {
    absl::StrAppend(&out, i ? ", " : "", i, " ", PartLabelName(static_cast<PartLabel>(i)));
  }
  return out;
}

absl::StatusOr<std::vector<PartLabel>> ParseLabelFile(const std::string& text, size_t expected) {
  std::vector<PartLabel> labels;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    const std::optional<PartLabel> label =
        ParsePartLabel(std::string_view(line.data(), line.size()));
    if (!label.has_value()) {
      return absl::InvalidArgumentError(
          absl::StrCat("label file line ", line_number, ": '", std::string(line),
                       "' is no part label; use a name or index of: ", LabelList()));
    }
    labels.push_back(*label);
  }
  if (labels.size() != expected) {
    return absl::InvalidArgumentError(absl::StrCat("label file has ", labels.size(),
                                                   " labels; the mesh file has ", expected,
                                                   " vertices (one label per vertex, in order)"));
  }
  return labels;
}

}  // namespace

absl::StatusOr<std::vector<PartLabel>> ImportPartLabels(std::string_view mesh_bytes,
                                                        std::string_view format_in,
                                                        double scale_to_m, const TriangleMesh& mesh,
                                                        const PartLabelSource& source) {
  if (source.kind == PartLabelSource::Kind::kNone) return std::vector<PartLabel>{};
  const std::string format = absl::AsciiStrToLower(std::string(format_in));
  FileVertices file;
  if (format == "ply") {
    const std::string property =
        source.kind == PartLabelSource::Kind::kPlyProperty ? source.ply_property : "";
    ASSIGN_OR_RETURN(file, ReadPlyVertices(mesh_bytes, property));
  } else if (format == "obj") {
    if (source.kind == PartLabelSource::Kind::kPlyProperty) {
      return absl::InvalidArgumentError(
          "an OBJ file has no vertex properties; give its labels as vertex colours or a label "
          "file");
    }
    file = ReadObjVertices(mesh_bytes);
  } else {
    return absl::InvalidArgumentError(absl::StrCat(
        "per-vertex part labels are read from PLY or OBJ files; this mesh is ", format));
  }

  std::vector<PartLabel> file_labels;
  switch (source.kind) {
    case PartLabelSource::Kind::kPlyProperty: {
      if (file.property.size() != file.positions.size()) {
        return absl::InvalidArgumentError(
            absl::StrCat("PLY vertices have no property '", source.ply_property,
                         "' (expected an integer 0..9: ", LabelList(), ")"));
      }
      for (size_t i = 0; i < file.property.size(); ++i) {
        const int v = file.property[i];
        if (v < 0 || v >= kPartLabelCount) {
          return absl::InvalidArgumentError(absl::StrCat("vertex ", i, " has ", source.ply_property,
                                                         " ", v,
                                                         "; labels are 0..9: ", LabelList()));
        }
        file_labels.push_back(static_cast<PartLabel>(v));
      }
      break;
    }
    case PartLabelSource::Kind::kVertexColours: {
      if (file.colours.size() != file.positions.size()) {
        return absl::InvalidArgumentError("mesh file has no colour on every vertex");
      }
      if (source.colour_tolerance < 0 || source.colour_tolerance > 127) {
        return absl::InvalidArgumentError(
            absl::StrCat("colour tolerance must be 0..127; got ", source.colour_tolerance));
      }
      for (size_t i = 0; i < file.colours.size(); ++i) {
        const Rgb c = file.colours[i];
        const std::optional<PartLabel> label = PartLabelFromColour(c, source.colour_tolerance);
        if (!label.has_value()) {
          return absl::InvalidArgumentError(absl::StrCat(
              "vertex ", i, " has colour (", c.r, ",", c.g, ",", c.b,
              "), which is no label "
              "colour within ",
              source.colour_tolerance,
              " per channel; the palette is "
              "Contain (255,255,0), Cut (255,0,0), Grasp (0,255,0), Pound (160,160,160), "
              "Scoop (0,255,255), Stick (0,150,0), Support (255,0,255), Wrap-grasp (0,0,255), "
              "None (255,255,255), Background (0,0,0)"));
        }
        file_labels.push_back(*label);
      }
      break;
    }
    case PartLabelSource::Kind::kLabelFile: {
      ASSIGN_OR_RETURN(file_labels, ParseLabelFile(source.label_file, file.positions.size()));
      break;
    }
    case PartLabelSource::Kind::kNone:
      break;
  }

  ASSIGN_OR_RETURN(const std::vector<int> file_vertex,
                   MatchFileVertices(file.positions, scale_to_m, mesh));
  std::vector<PartLabel> labels(mesh.vertices.size());
  for (size_t v = 0; v < mesh.vertices.size(); ++v) labels[v] = file_labels[file_vertex[v]];
  return labels;
}

std::string WriteLabelledPlyBinary(const TriangleMesh& mesh, const std::vector<PartLabel>& labels) {
  return WritePlyBinary(mesh, PackPartLabels(labels));
}

}  // namespace afford
