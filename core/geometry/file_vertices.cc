#include "core/geometry/file_vertices.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/base/status_macros.h"
#include "core/geometry/nearest_points.h"

namespace afford {
namespace {

// ---- PLY: the vertex element only (positions, one integer property, colours).

struct PlyProperty {
  std::string name;
  std::string type;
};

int PlyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double ReadBinaryValue(const char* p, const std::string& t, bool big_endian) {
  const int size = PlyTypeSize(t);
  char buf[8];
  std::memcpy(buf, p, size);
  if (big_endian) std::reverse(buf, buf + size);
  auto as = [&](auto v) {
    std::memcpy(&v, buf, sizeof v);
    return static_cast<double>(v);
  };
  if (t == "char" || t == "int8") return as(int8_t{});
  if (t == "uchar" || t == "uint8") return as(uint8_t{});
  if (t == "short" || t == "int16") return as(int16_t{});
  if (t == "ushort" || t == "uint16") return as(uint16_t{});
  if (t == "int" || t == "int32") return as(int32_t{});
  if (t == "uint" || t == "uint32") return as(uint32_t{});
  if (t == "float" || t == "float32") return as(float{});
  return as(double{});
}

bool IsFloatType(const std::string& t) {
  return t == "float" || t == "float32" || t == "double" || t == "float64";
}

}  // namespace

absl::StatusOr<FileVertices> ReadPlyVertices(std::string_view bytes,
                                             const std::string& integer_property) {
  const size_t end = bytes.find("end_header");
  if (end == std::string_view::npos) {
    return absl::InvalidArgumentError("PLY file has no end_header line");
  }
  size_t body = bytes.find('\n', end);
  if (body == std::string_view::npos) return absl::InvalidArgumentError("PLY file has no body");
  ++body;
  std::string format;
  std::vector<PlyProperty> props;
  long vertex_count = -1;
  bool in_vertex = false, vertex_seen = false;
  for (absl::string_view line : absl::StrSplit(absl::string_view(bytes.data(), end), '\n')) {
    std::vector<std::string> w =
        absl::StrSplit(absl::StripAsciiWhitespace(line), ' ', absl::SkipEmpty());
    if (w.empty()) continue;
    if (w[0] == "format" && w.size() > 1) format = w[1];
    if (w[0] == "element" && w.size() > 2) {
      in_vertex = w[1] == "vertex";
      if (!in_vertex && !vertex_seen) {
        return absl::InvalidArgumentError(
            "PLY file has an element before 'vertex'; per-vertex labels and colours are read "
            "with the vertex element first");
      }
      if (in_vertex) {
        vertex_seen = true;
        if (!absl::SimpleAtoi(w[2], &vertex_count) || vertex_count < 0) {
          return absl::InvalidArgumentError("PLY vertex count is not a number");
        }
      }
    }
    if (w[0] == "property" && in_vertex) {
      if (w.size() > 1 && w[1] == "list") {
        return absl::InvalidArgumentError("PLY vertex element has a list property; not supported");
      }
      if (w.size() < 3 || PlyTypeSize(w[1]) == 0) {
        return absl::InvalidArgumentError(
            absl::StrCat("PLY vertex property '", std::string(line), "' is not understood"));
      }
      props.push_back({w[2], w[1]});
    }
  }
  if (vertex_count < 0) return absl::InvalidArgumentError("PLY file has no vertex element");
  auto find = [&](std::initializer_list<const char*> names) {
    for (size_t i = 0; i < props.size(); ++i) {
      for (const char* n : names) {
        if (props[i].name == n) return static_cast<int>(i);
      }
    }
    return -1;
  };
  const int ix = find({"x"}), iy = find({"y"}), iz = find({"z"});
  if (ix < 0 || iy < 0 || iz < 0) return absl::InvalidArgumentError("PLY vertices lack x, y, z");
  const int il = integer_property.empty() ? -1 : find({integer_property.c_str()});
  const int ir = find({"red", "r", "diffuse_red"}), ig = find({"green", "g", "diffuse_green"}),
            ib = find({"blue", "b", "diffuse_blue"});
  const bool has_colour = ir >= 0 && ig >= 0 && ib >= 0;

  FileVertices out;
  out.positions.reserve(vertex_count);
  std::vector<double> values(props.size());
  auto take = [&]() {
    out.positions.emplace_back(values[ix], values[iy], values[iz]);
    if (il >= 0) out.property.push_back(static_cast<int>(std::lround(values[il])));
    if (has_colour) {
      auto channel = [&](int i) {
        const double v = IsFloatType(props[i].type) ? values[i] * 255.0 : values[i];
        return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
      };
      out.colours.push_back({channel(ir), channel(ig), channel(ib)});
    }
  };
  if (format == "ascii") {
    std::istringstream in{std::string(bytes.substr(body))};
    for (long v = 0; v < vertex_count; ++v) {
      for (double& value : values) {
        if (!(in >> value)) {
          return absl::InvalidArgumentError(
              absl::StrCat("PLY body ends inside vertex ", v, " of ", vertex_count));
        }
      }
      take();
    }
  } else if (format == "binary_little_endian" || format == "binary_big_endian") {
    const bool big = format == "binary_big_endian";
    size_t stride = 0;
    for (const PlyProperty& p : props) stride += PlyTypeSize(p.type);
    if (bytes.size() - body < stride * static_cast<size_t>(vertex_count)) {
      return absl::InvalidArgumentError("PLY body is shorter than its vertex element");
    }
    const char* p = bytes.data() + body;
    for (long v = 0; v < vertex_count; ++v) {
      for (size_t i = 0; i < props.size(); ++i) {
        values[i] = ReadBinaryValue(p, props[i].type, big);
        p += PlyTypeSize(props[i].type);
      }
      take();
    }
  } else {
    return absl::InvalidArgumentError(absl::StrCat("PLY format '", format, "' is not understood"));
  }
  return out;
}

// ---- OBJ: `v x y z [r g b]` lines (colours in 0..1, the common extension).
FileVertices ReadObjVertices(std::string_view bytes) {
  FileVertices out;
  bool all_coloured = true;
  for (absl::string_view line :
       absl::StrSplit(absl::string_view(bytes.data(), bytes.size()), '\n')) {
    line = absl::StripLeadingAsciiWhitespace(line);
    if (line.size() < 2 || line[0] != 'v' || (line[1] != ' ' && line[1] != '\t')) continue;
    std::istringstream in{std::string(line.substr(2))};
    double x = 0, y = 0, z = 0, r = 0, g = 0, b = 0;
    in >> x >> y >> z;
    out.positions.emplace_back(x, y, z);
    if (in >> r >> g >> b) {
      auto channel = [](double c) {
        return static_cast<uint8_t>(std::clamp(std::lround(c * 255.0), 0L, 255L));
      };
      out.colours.push_back({channel(r), channel(g), channel(b)});
    } else {
      all_coloured = false;
    }
  }
  if (!all_coloured) out.colours.clear();
  return out;
}

absl::StatusOr<std::vector<int>> MatchFileVertices(const std::vector<Eigen::Vector3d>& positions,
                                                   double scale_to_m, const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3f> scaled(positions.size());
  for (size_t i = 0; i < scaled.size(); ++i) scaled[i] = (positions[i] * scale_to_m).cast<float>();
  const NearestPoints index(std::move(scaled));
  const double diagonal = ComputeBoundingBox(mesh.vertices).Diagonal();
  const float tolerance = static_cast<float>(1e-5 * diagonal + 1e-9);
  std::vector<int> file_vertex(mesh.vertices.size());
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    float sq = 0;
    const int nearest = index.Nearest(mesh.vertices[v].cast<float>(), tolerance * tolerance, &sq);
    if (nearest < 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "mesh vertex ", v,
          " has no vertex of the file's vertex list at its place (the file "
          "moves vertices, e.g. by node transforms); its labels or colours cannot be matched"));
    }
    file_vertex[v] = nearest;
  }
  return file_vertex;
}

}  // namespace afford
