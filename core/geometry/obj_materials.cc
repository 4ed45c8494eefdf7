#include "core/geometry/obj_materials.h"

#include <Eigen/Core>
#include <algorithm>
#include <cstdlib>
#include <map>
#include <memory>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/geometry/texture_image.h"

namespace afford {
namespace {

struct Material {
  std::optional<Eigen::Vector3d> diffuse;  // Kd, 0..1
  std::string texture_path;                // map_Kd, relative to the OBJ's folder
  std::shared_ptr<const TextureImage> texture;
  double opacity = 1;  // `d`, or 1 - `Tr`: below kMinOpacity a camera sees through the surface
};

std::vector<std::string> Tokens(absl::string_view line) {
  return absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
}

bool IsNumber(const std::string& token) {
  char* end = nullptr;
  std::strtod(token.c_str(), &end);
  return end != token.c_str() && *end == '\0';
}

// The lines of `text`, without their line ends and leading blanks.
std::vector<absl::string_view> Lines(absl::string_view text) {
  std::vector<absl::string_view> lines = absl::StrSplit(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();  // after the last line end
  for (absl::string_view& line : lines) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    line = absl::StripLeadingAsciiWhitespace(line);
  }
  return lines;
}

// The folder part of `path` ("" or ending in '/').
std::string FolderOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? "" : path.substr(0, slash + 1);
}

// A path as an MTL file writes it, with '/' for Windows' '\'.
std::string Slashed(std::string path) {
  std::replace(path.begin(), path.end(), '\\', '/');
  return path;
}

// The file a `map_Kd` line names after its options (-o, -s, -t with one to three numbers,
// -mm with two, -bm, -blendu, -boost, -clamp, ... with one), spaces and all.
std::string MapFile(const std::vector<std::string>& tokens) {
  size_t i = 1;
  auto before_last = [&] { return i + 1 < tokens.size(); };  // the file is the last token(s)
  while (before_last() && tokens[i].size() > 1 && tokens[i][0] == '-') {
    const std::string& option = tokens[i++];
    if (option == "-o" || option == "-s" || option == "-t") {
      for (int n = 0; n < 3 && before_last() && IsNumber(tokens[i]); ++n) ++i;
    } else {
      for (int n = option == "-mm" ? 2 : 1; n > 0 && before_last(); --n) ++i;
    }
  }
  return absl::StrJoin(tokens.begin() + static_cast<long>(std::min(i, tokens.size())), tokens.end(),
                       " ");
}

// The materials of the library at `library_path`, added to `materials`.
absl::Status ReadMaterialLibrary(const std::string& library_path,
                                 const ObjSideFileReader& read_side_file,
                                 std::map<std::string, Material>& materials,
                                 std::vector<std::string>& files) {
  const std::optional<std::string> text = read_side_file(library_path);
  if (!text) {
    return absl::NotFoundError(
        absl::StrCat("the OBJ's material library '", library_path, "' cannot be read"));
  }
  files.push_back(library_path);
  Material* current = nullptr;
  for (absl::string_view line : Lines(*text)) {
    const std::vector<std::string> tokens = Tokens(line);
    if (tokens.empty()) continue;
    if (tokens[0] == "newmtl") {
      current = &materials[absl::StrJoin(tokens.begin() + 1, tokens.end(), " ")];
    } else if (current != nullptr && tokens[0] == "Kd" && tokens.size() >= 4 &&
               IsNumber(tokens[1]) && IsNumber(tokens[2]) && IsNumber(tokens[3])) {
      current->diffuse = Eigen::Vector3d(std::atof(tokens[1].c_str()), std::atof(tokens[2].c_str()),
                                         std::atof(tokens[3].c_str()));
    } else if (current != nullptr && (tokens[0] == "d" || tokens[0] == "Tr") &&
               tokens.size() >= 2 && IsNumber(tokens.back())) {
      const double value = std::atof(tokens.back().c_str());  // after `-halo`, if any
      current->opacity = tokens[0] == "d" ? value : 1 - value;
    } else if (current != nullptr && tokens[0] == "map_Kd") {
      const std::string file = Slashed(MapFile(tokens));
      if (!file.empty()) current->texture_path = FolderOf(library_path) + file;
    }
  }
  return absl::OkStatus();
}

absl::Status LoadTexture(Material& material, const ObjSideFileReader& read_side_file,
                         std::map<std::string, std::shared_ptr<const TextureImage>>& decoded,
                         std::vector<std::string>& files) {
  auto known = decoded.find(material.texture_path);
  if (known != decoded.end()) {
    material.texture = known->second;
    return absl::OkStatus();
  }
  const std::optional<std::string> bytes = read_side_file(material.texture_path);
  if (!bytes) {
    return absl::NotFoundError(
        absl::StrCat("the texture '", material.texture_path, "' (map_Kd) cannot be read"));
  }
  std::optional<TextureImage> image =
      DecodeTextureImage(reinterpret_cast<const unsigned char*>(bytes->data()), bytes->size());
  if (!image) {
    return absl::InvalidArgumentError(absl::StrCat("the texture '", material.texture_path,
                                                   "' is not a PNG or JPEG image of at most ",
                                                   kMaxTextureSide, " px a side"));
  }
  files.push_back(material.texture_path);
  material.texture = std::make_shared<const TextureImage>(*std::move(image));
  decoded[material.texture_path] = material.texture;
  return absl::OkStatus();
}

// A 1-based OBJ index (negative: counted back from the last so far) as 0-based; -1 if none.
int Resolve(const std::string& token, size_t count) {
  if (token.empty()) return -1;
  const long index = std::strtol(token.c_str(), nullptr, 10);
  if (index > 0 && static_cast<size_t>(index) <= count) return static_cast<int>(index - 1);
  if (index < 0 && static_cast<size_t>(-index) <= count)
    return static_cast<int>(static_cast<long>(count) + index);
  return -1;
}

}  // namespace

absl::StatusOr<std::optional<BakedObjColours>> BakeObjMaterialColours(
    std::string_view obj, const ObjSideFileReader& read_side_file) {
  const std::vector<absl::string_view> lines = Lines(absl::string_view(obj.data(), obj.size()));
  std::vector<std::vector<std::string>> line_tokens;  // each line's, read once for three passes
  line_tokens.reserve(lines.size());
  for (absl::string_view line : lines) line_tokens.push_back(Tokens(line));
  BakedObjColours baked;
  std::map<std::string, Material> materials;
  std::map<std::string, std::shared_ptr<const TextureImage>> decoded;
  std::vector<std::string> libraries;
  bool every_vertex_coloured = true;
  size_t vertex_count = 0;
  for (const std::vector<std::string>& tokens : line_tokens) {
    if (tokens.empty()) continue;
    if (tokens[0] == "mtllib") {
      for (size_t i = 1; i < tokens.size(); ++i) libraries.push_back(Slashed(tokens[i]));
    } else if (tokens[0] == "v") {
      ++vertex_count;
      every_vertex_coloured &= tokens.size() >= 7;
    }
  }
  if (libraries.empty() || (every_vertex_coloured && vertex_count > 0)) return std::nullopt;
  for (const std::string& library : libraries) {
    const absl::Status read = ReadMaterialLibrary(library, read_side_file, materials, baked.files);
    if (!read.ok()) return read;
  }

  std::vector<Eigen::Vector2d> texture_coordinates;
  std::vector<Eigen::Vector3d> colour_sum(vertex_count, Eigen::Vector3d::Zero());
  std::vector<int> corners(vertex_count, 0);
  size_t vertices_so_far = 0, faces = 0, uncoloured_faces = 0;
  Material* material = nullptr;
  for (const std::vector<std::string>& tokens : line_tokens) {
    if (tokens.empty()) continue;
    if (tokens[0] == "v") {
      ++vertices_so_far;
    } else if (tokens[0] == "vt" && tokens.size() >= 3) {
      texture_coordinates.emplace_back(std::atof(tokens[1].c_str()), std::atof(tokens[2].c_str()));
    } else if (tokens[0] == "usemtl") {
      const std::string name = absl::StrJoin(tokens.begin() + 1, tokens.end(), " ");
      auto it = materials.find(name);
      if (it == materials.end()) {
        return absl::InvalidArgumentError(
            absl::StrCat("the OBJ uses the material '", name, "', which no library defines"));
      }
      material = &it->second;
      if (material->opacity < kMinOpacity) {
        return absl::InvalidArgumentError(absl::StrCat(
            "the OBJ's material '", name, "' is transparent (opacity ", material->opacity,
            "): a camera sees what is behind it, not the material's colour"));
      }
      if (!material->texture_path.empty() && !material->texture) {
        const absl::Status loaded = LoadTexture(*material, read_side_file, decoded, baked.files);
        if (!loaded.ok()) return loaded;
      }
    } else if (tokens[0] == "f") {
      ++faces;
      bool coloured = material != nullptr;
      std::vector<std::pair<int, Eigen::Vector3d>> face;
      for (size_t c = 1; c < tokens.size() && coloured; ++c) {
        const std::vector<std::string> parts = absl::StrSplit(tokens[c], '/');
        const int v = Resolve(parts[0], vertices_so_far);
        const int t = parts.size() > 1 ? Resolve(parts[1], texture_coordinates.size()) : -1;
        if (v < 0) continue;
        const Eigen::Vector3d kd = material->diffuse.value_or(Eigen::Vector3d::Ones());
        if (material->texture && t >= 0) {
          const Rgb texel =
              material->texture->At(texture_coordinates[t].x(), texture_coordinates[t].y());
          face.emplace_back(v, Eigen::Vector3d(texel.r, texel.g, texel.b).cwiseProduct(kd));
        } else if (material->diffuse) {
          face.emplace_back(v, *material->diffuse * 255.0);
        } else {
          coloured = false;
        }
      }
      if (!coloured) {
        ++uncoloured_faces;
        continue;
      }
      for (const auto& [v, colour] : face) {
        colour_sum[v] += colour;
        ++corners[v];
      }
    }
  }
  if (uncoloured_faces > 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        uncoloured_faces, " of the OBJ's ", faces,
        " faces have no colour from a material (none is in use there, or it has neither Kd nor "
        "map_Kd, or its texture has no coordinates on the face)"));
  }

  size_t vertex = 0;
  for (size_t l = 0; l < lines.size(); ++l) {
    const absl::string_view line = lines[l];
    const std::vector<std::string>& tokens = line_tokens[l];
    if (!tokens.empty() && tokens[0] == "v" && tokens.size() >= 4) {
      Eigen::Vector3d colour(255, 255, 255);
      if (corners[vertex] > 0) {
        colour = colour_sum[vertex] / corners[vertex];
        ++baked.coloured_vertices;
      }
      colour = (colour / 255.0).cwiseMax(0.0).cwiseMin(1.0);
      absl::StrAppend(&baked.obj, "v ", tokens[1], " ", tokens[2], " ", tokens[3],
                      absl::StrFormat(" %.4f %.4f %.4f\n", colour.x(), colour.y(), colour.z()));
      ++vertex;
    } else if (!tokens.empty() && tokens[0] == "v") {
      absl::StrAppend(&baked.obj, line, "\n");
      ++vertex;
    } else if (!tokens.empty() && tokens[0] == "mtllib") {
      absl::StrAppend(&baked.obj, "# ", line, "  (its colours are baked into the vertices)\n");
    } else {
      absl::StrAppend(&baked.obj, line, "\n");
    }
  }
  return baked;
}

}  // namespace afford
