#include "core/geometry/mesh_io.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cassert>
#include <cmath>
#include <cstring>
#include <exception>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

namespace afford {

const std::vector<std::string>& SupportedMeshFormats() {
  static const std::vector<std::string> kFormats = {"obj", "ply", "stl", "off", "glb", "gltf"};
  return kFormats;
}

namespace {

// Walks the node tree so that node transforms (glTF, some OBJ exporters) are applied.
void CollectTriangles(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                      ImportedMesh& out, bool& bad_index, bool& non_finite) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  for (unsigned m = 0; m < node.mNumMeshes; ++m) {
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[m]];
    const int base = static_cast<int>(out.mesh.vertices.size());
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D p = transform * mesh.mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) non_finite = true;
      out.mesh.vertices.emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) {
        ++out.skipped_primitives;
        continue;
      }
      Eigen::Vector3i tri;
      for (int c = 0; c < 3; ++c) {
        if (face.mIndices[c] >= mesh.mNumVertices) bad_index = true;
        tri[c] = base + static_cast<int>(face.mIndices[c]);
      }
      if (!bad_index) out.mesh.faces.push_back(tri);
      ++out.input_triangles;
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) {
    CollectTriangles(scene, *node.mChildren[c], transform, out, bad_index, non_finite);
  }
}

// assimp's PLY and OFF readers accept an index past the vertex list and clamp or crash
// later; a plain text pre-check gives the user the exact line instead.
absl::Status CheckOffIndices(std::string_view bytes) {
  const std::string_view text = bytes;
  size_t i = 0;
  auto next_line = [&](std::string_view& line) {
    while (i < text.size()) {
      size_t end = text.find('\n', i);
      if (end == std::string::npos) end = text.size();
      line = text.substr(i, end - i);
      i = end + 1;
      const size_t hash = line.find('#');
      if (hash != std::string_view::npos) line = line.substr(0, hash);
      if (line.find_first_not_of(" \t\r") != std::string_view::npos) return true;
    }
    return false;
  };
  std::string_view line;
  if (!next_line(line)) return absl::OkStatus();
  if (absl::StripAsciiWhitespace(std::string(line)) == "OFF" && !next_line(line))
    return absl::OkStatus();
  // The counts line: "NV NF [NE]", whole numbers. assimp loops for hours on a count that is
  // not one, or on counts the file's lines cannot hold (found by fuzzing).
  const std::vector<std::string> counts = absl::StrSplit(
      absl::string_view(line.data(), line.size()), absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
  long nv = 0, nf = 0, ne = 0;
  if ((counts.size() != 2 && counts.size() != 3) || !absl::SimpleAtoi(counts[0], &nv) ||
      !absl::SimpleAtoi(counts[1], &nf) ||
      (counts.size() == 3 && !absl::SimpleAtoi(counts[2], &ne)) || nv < 0 || nf < 0 || ne < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("could not parse off file: its counts line '", std::string(line),
                     "' is not 'VERTICES FACES [EDGES]' in whole numbers"));
  }
  const size_t rest = std::min(i, text.size());  // the counts line may be the last
  const size_t lines_left = static_cast<size_t>(std::count(text.begin() + rest, text.end(), '\n')) +
                            (rest == text.size() || text.back() == '\n' ? 0 : 1);
  if (static_cast<size_t>(nv) > lines_left || static_cast<size_t>(nf) > lines_left - nv) {
    return absl::InvalidArgumentError(absl::StrCat(
        "could not parse off file: it declares ", nv, " vertices and ", nf,
        " faces, one line each, but has only ", lines_left, " lines after its counts"));
  }
  for (long v = 0; v < nv; ++v) {
    if (!next_line(line)) return absl::OkStatus();
  }
  for (long f = 0; f < nf; ++f) {
    if (!next_line(line)) return absl::OkStatus();
    std::string s(line);
    char* p = s.data();
    char* end = nullptr;
    const long n = std::strtol(p, &end, 10);
    p = end;
    for (long k = 0; k < n; ++k) {
      const long idx = std::strtol(p, &end, 10);
      if (end == p) break;
      p = end;
      if (idx < 0 || idx >= nv) {
        return absl::InvalidArgumentError(
            absl::StrCat("OFF face ", f, " uses vertex index ", idx, "; the file declares ", nv,
                         " vertices, so indices must be in [0, ", nv - 1, "]"));
      }
    }
  }
  return absl::OkStatus();
}

bool IsPlyType(const std::string& type) {
  static const char* kTypes[] = {"char",  "uchar",  "short",   "ushort", "int",   "uint",
                                 "float", "double", "int8",    "uint8",  "int16", "uint16",
                                 "int32", "uint32", "float32", "float64"};
  return std::find(std::begin(kTypes), std::end(kTypes), type) != std::end(kTypes);
}

// assimp's PLY reader loops forever on some malformed headers (an element count that is not
// a number, a mangled property line); the header is small, so its grammar is checked here
// first, line by line.
// A PLY element or property name: a letter or '_', then letters, digits, '_' or '-'. assimp
// reads a name that starts with digits as a count (an element named "4294967295vertex"
// reserved 96 GB for it).
bool IsPlyName(const std::string& name) {
  auto letter = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; };
  if (name.empty() || !letter(name[0])) return false;
  for (const char c : name) {
    if (!letter(c) && !(c >= '0' && c <= '9') && c != '-') return false;
  }
  return true;
}

absl::Status CheckPlyHeader(std::string_view bytes) {
  const std::string_view head = bytes.substr(0, 1 << 16);
  size_t end = head.find("\nend_header");
  while (end != std::string_view::npos && end + 11 < head.size() && head[end + 11] != '\n' &&
         head[end + 11] != '\r') {
    end = head.find("\nend_header", end + 1);
  }
  if (end != std::string_view::npos) ++end;  // the start of the end_header line
  const bool starts = bytes.substr(0, 4) == "ply\n" || bytes.substr(0, 5) == "ply\r\n";
  if (!starts || end == std::string_view::npos) {
    return absl::InvalidArgumentError(
        "could not parse ply file: it must start with 'ply' and have an 'end_header' line "
        "within its first 64 KiB");
  }
  // What each element needs at least, so that a header claiming 100 million vertices in a
  // file of a few hundred bytes is refused before anything is allocated for them.
  struct Property {
    bool list = false;
    uint64_t count_size = 0, item_size = 0;  // a scalar's size is item_size
    std::string name;
  };
  struct Element {
    std::string name;
    uint64_t count = 0;
    uint64_t min_bytes = 0;  // per element
    std::vector<Property> properties;
  };
  std::vector<Element> elements;
  bool has_format = false, ascii = false;
  auto scalar_size = [](const std::string& type) -> uint64_t {
    if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
    if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
    if (type == "double" || type == "float64") return 8;
    return 4;  // int, uint, float and their sized names
  };
  bool first = true;
  for (absl::string_view line : absl::StrSplit(absl::string_view(bytes.data(), end), '\n')) {
    const std::vector<std::string> words =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    const bool magic = first;  // the "ply" line, checked above
    first = false;
    if (words.empty() || magic) continue;
    auto bad_line = [&](const char* expected) {
      return absl::InvalidArgumentError(absl::StrCat("could not parse ply file: header line '",
                                                     std::string(line), "' is not ", expected));
    };
    if (words[0] == "comment" || words[0] == "obj_info") continue;
    if (words[0] == "property") {
      const bool list = words.size() == 5 && words[1] == "list" && IsPlyType(words[2]) &&
                        IsPlyType(words[3]) && IsPlyName(words[4]);
      const bool scalar = words.size() == 3 && IsPlyType(words[1]) && IsPlyName(words[2]);
      if (elements.empty() || !(list || scalar)) {
        return bad_line(
            "'property TYPE NAME' or 'property list TYPE TYPE NAME' after an element line");
      }
    } else if (words[0] != "format" && words[0] != "element") {
      return bad_line("a PLY header line (format, element, property, comment, end_header)");
    }
    if (words[0] == "format") {
      has_format =
          words.size() >= 2 && (words[1] == "ascii" || words[1] == "binary_little_endian" ||
                                words[1] == "binary_big_endian");
      ascii = words.size() >= 2 && words[1] == "ascii";
    } else if (words[0] == "element") {
      uint64_t count = 0;
      if (words.size() != 3 || !IsPlyName(words[1]) || !absl::SimpleAtoi(words[2], &count)) {
        return absl::InvalidArgumentError(absl::StrCat("could not parse ply file: header line '",
                                                       std::string(line),
                                                       "' is not 'element NAME COUNT'"));
      }
      elements.push_back({words[1], count, 0, {}});
    } else if (words[0] == "property" && !elements.empty() && words.size() >= 3) {
      // ASCII: a value and a separator at least; binary: the type's size (a list: its count).
      const bool list = words[1] == "list";
      elements.back().min_bytes += ascii ? 2 : scalar_size(list ? words[2] : words[1]);
      elements.back().properties.push_back(
          list ? Property{true, scalar_size(words[2]), scalar_size(words[3]), words[4]}
               : Property{false, 0, scalar_size(words[1]), words[2]});
    }
  }
  if (!has_format) {
    return absl::InvalidArgumentError(
        "could not parse ply file: no 'format ascii|binary_little_endian|binary_big_endian 1.0' "
        "line in the header");
  }
  const size_t line_end = bytes.find('\n', end);
  const uint64_t body =
      line_end == std::string_view::npos ? 0 : bytes.size() - std::min(bytes.size(), line_end + 1);
  uint64_t needed = 0;
  for (const Element& e : elements) {
    const uint64_t per = std::max<uint64_t>(e.min_bytes, 1);
    if (e.count > body / per || needed + e.count * per > body) {
      return absl::InvalidArgumentError(
          absl::StrCat("could not parse ply file: its header declares ", e.count, " ", e.name,
                       " elements, which need at least ", e.count * per,
                       " bytes, but the file has ", body, " bytes after its header"));
    }
    needed += e.count * per;
  }
  // The body is walked once: every list must lie inside the file, and a face must have at
  // least three corners (assimp's triangulation aborts the process on a face of none).
  auto few_corners = [](const std::string& element, uint64_t item, uint64_t corners) {
    return absl::InvalidArgumentError(absl::StrCat(
        "could not parse ply file: ", element, " ", item, " has ", corners,
        " corners; a face needs at least 3 (does the header's vertex count match the file's "
        "vertices?)"));
  };
  if (ascii) {
    size_t at = line_end + 1;
    auto next_token = [&](std::string_view& token) {
      at = bytes.find_first_not_of(" \t\r\n", at);
      if (at == std::string_view::npos) return false;
      const size_t end_token = std::min(bytes.find_first_of(" \t\r\n", at), bytes.size());
      token = bytes.substr(at, end_token - at);
      at = end_token;
      return true;
    };
    // Every value of an ASCII body is a number: assimp's reader stops at a NUL byte inside a
    // value and its triangulation then aborts the process (found by fuzzing).
    auto number_like = [](std::string_view t) {
      return std::all_of(t.begin(), t.end(), [](char ch) {
        return (ch >= '0' && ch <= '9') || std::strchr("+-.eEnaifNAIF", ch) != nullptr;
      });
    };
    auto not_number = [](const std::string& element, uint64_t item, std::string_view t) {
      return absl::InvalidArgumentError(absl::StrCat(
          "could not parse ply file: ", element, " ", item, " holds '",
          absl::CHexEscape(absl::string_view(t.data(), std::min<size_t>(t.size(), 32))),
          "', not a number"));
    };
    std::string_view token;
    for (const Element& e : elements) {
      for (uint64_t item = 0; item < e.count; ++item) {
        for (const Property& property : e.properties) {
          if (!next_token(token)) return absl::OkStatus();  // short: assimp says so
          if (!number_like(token)) return not_number(e.name, item, token);
          if (!property.list) continue;
          uint64_t corners = 0;
          if (!absl::SimpleAtoi(absl::string_view(token.data(), token.size()), &corners)) {
            return absl::InvalidArgumentError(absl::StrCat(
                "could not parse ply file: ", e.name, " ", item, " starts its list with '",
                std::string(token.substr(0, 32)), "', not a count"));
          }
          if (e.name == "face" && corners < 3) return few_corners(e.name, item, corners);
          for (uint64_t k = 0; k < corners; ++k) {
            if (!next_token(token)) return absl::OkStatus();
            if (!number_like(token)) return not_number(e.name, item, token);
          }
        }
      }
    }
    return absl::OkStatus();
  }
  const bool little = bytes.substr(0, 64).find("binary_little_endian") != std::string_view::npos;
  const unsigned char* p = reinterpret_cast<const unsigned char*>(bytes.data()) + line_end + 1;
  const unsigned char* const stop =
      reinterpret_cast<const unsigned char*>(bytes.data()) + bytes.size();
  auto read_count = [&](uint64_t size) {
    uint64_t v = 0;
    for (uint64_t b = 0; b < size; ++b) {
      const uint64_t byte = p[little ? b : size - 1 - b];
      v |= byte << (8 * b);
    }
    p += size;
    return v;
  };
  for (const Element& e : elements) {
    for (uint64_t item = 0; item < e.count; ++item) {
      for (const Property& property : e.properties) {
        if (!property.list) {
          if (static_cast<uint64_t>(stop - p) < property.item_size) break;
          p += property.item_size;
          continue;
        }
        if (static_cast<uint64_t>(stop - p) < property.count_size) break;
        const uint64_t corners = read_count(property.count_size);
        if (e.name == "face" && corners < 3) return few_corners(e.name, item, corners);
        if (corners > static_cast<uint64_t>(stop - p) / std::max<uint64_t>(property.item_size, 1)) {
          return absl::InvalidArgumentError(
              absl::StrCat("could not parse ply file: ", e.name, " ", item, " lists ", corners,
                           " entries, more than the rest of the file holds"));
        }
        p += corners * property.item_size;
      }
    }
  }
  return absl::OkStatus();
}

// assimp parses glTF JSON recursively: a file nesting arrays 200,000 deep overflows the stack
// (a remote crash through AddModel). Real glTF nests about ten levels; the text is scanned
// (outside strings) before assimp sees it.
constexpr int kMaxJsonDepth = 64;

absl::Status CheckJsonDepth(std::string_view json, std::string_view format) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : json) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) {
        return absl::InvalidArgumentError(absl::StrCat(
            "could not parse ", std::string(format), " file: its JSON nests deeper than ",
            kMaxJsonDepth, " levels (a glTF scene needs about ten)"));
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return absl::OkStatus();
}

// assimp also walks the node hierarchy recursively: a chain of 100,000 nodes, each the child of
// the one before, is flat JSON and still overflows the stack. Real scenes nest a few levels.
constexpr int kMaxNodeDepth = 256;

absl::Status CheckGltfNodes(std::string_view json, std::string_view format) {
  const nlohmann::json gltf = nlohmann::json::parse(json.begin(), json.end(), nullptr, false);
  if (gltf.is_discarded() || !gltf.is_object()) return absl::OkStatus();  // assimp says why
  const auto nodes = gltf.find("nodes");
  if (nodes == gltf.end() || !nodes->is_array()) return absl::OkStatus();
  const size_t n = nodes->size();
  std::vector<std::vector<size_t>> children(n);
  std::vector<int> parents(n, 0);
  for (size_t i = 0; i < n; ++i) {
    const nlohmann::json& node = (*nodes)[i];
    if (!node.is_object() || !node.contains("children") || !node["children"].is_array()) continue;
    for (const nlohmann::json& c : node["children"]) {
      if (!c.is_number_unsigned() || c.get<size_t>() >= n) continue;  // assimp says why
      children[i].push_back(c.get<size_t>());
      ++parents[c.get<size_t>()];
    }
  }
  // Depth-first from every node without a parent, on an explicit stack; a node met twice on
  // one path is a cycle, and a node with two parents is a DAG that assimp would expand.
  std::vector<int> depth(n, 0);
  std::vector<char> state(n, 0);  // 0 unseen, 1 on the path, 2 done
  for (size_t root = 0; root < n; ++root) {
    if (parents[root] != 0) continue;
    std::vector<std::pair<size_t, size_t>> path = {{root, 0}};
    depth[root] = 1;
    state[root] = 1;
    while (!path.empty()) {
      auto& [node, next] = path.back();
      if (next == children[node].size()) {
        state[node] = 2;
        path.pop_back();
        continue;
      }
      const size_t child = children[node][next++];
      if (state[child] != 0) {
        return absl::InvalidArgumentError(
            absl::StrCat("could not parse ", std::string(format), " file: node ", child,
                         " is reached twice in the node hierarchy (a cycle or a shared child)"));
      }
      depth[child] = depth[node] + 1;
      if (depth[child] > kMaxNodeDepth) {
        return absl::InvalidArgumentError(absl::StrCat("could not parse ", std::string(format),
                                                       " file: its node hierarchy "
                                                       "nests deeper than ",
                                                       kMaxNodeDepth, " levels"));
      }
      state[child] = 1;
      path.emplace_back(child, 0);
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (state[i] == 0) {
      return absl::InvalidArgumentError(absl::StrCat("could not parse ", std::string(format),
                                                     " file: node ", i, " is in a cycle"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckGltfJson(std::string_view json, std::string_view format) {
  absl::Status depth = CheckJsonDepth(json, format);
  if (!depth.ok()) return depth;
  return CheckGltfNodes(json, format);
}

// The JSON chunk of a binary glTF: a 12-byte header, then the chunk's length and type.
absl::Status CheckGlbJson(std::string_view bytes) {
  if (bytes.size() < 20 || bytes.substr(0, 4) != "glTF") {
    return absl::InvalidArgumentError(
        "could not parse glb file: it must start with the 'glTF' magic and a JSON chunk");
  }
  uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, sizeof length);
  if (bytes.substr(16, 4) != "JSON" || length > bytes.size() - 20) {
    return absl::InvalidArgumentError(absl::StrCat(
        "could not parse glb file: its first chunk must be JSON and lie inside the file (", length,
        " bytes announced, ", bytes.size() - 20, " follow)"));
  }
  return CheckGltfJson(bytes.substr(20, length), "glb");
}

// OBJ `f` records with fewer than three vertices are lines, common in exported furniture;
// Blender, MeshLab and trimesh drop them, while assimp's validation refuses the whole file.
// Returns the file without them (empty when it has none) and counts them.
std::string WithoutObjLineFaces(std::string_view bytes, int& dropped) {
  dropped = 0;
  std::string out;
  size_t copied = 0;  // bytes of `bytes` already in `out`
  for (size_t start = 0; start < bytes.size();) {
    size_t stop = bytes.find('\n', start);
    if (stop == std::string_view::npos) stop = bytes.size();
    const std::string_view line = bytes.substr(start, stop - start);
    if (line.size() > 2 && line[0] == 'f' && (line[1] == ' ' || line[1] == '\t')) {
      const std::vector<absl::string_view> refs =
          absl::StrSplit(absl::string_view(line.data() + 2, line.size() - 2),
                         absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
      if (refs.size() < 3) {
        out.append(bytes.substr(copied, start - copied));
        copied = std::min(bytes.size(), stop + 1);
        ++dropped;
      }
    }
    start = stop + 1;
  }
  if (dropped > 0) out.append(bytes.substr(copied));
  return out;
}

// assimp names a file read from memory "$$$___magic___$$$.<format>": said as the user's file.
std::string ImporterError(const Assimp::Importer& importer, const std::string& format) {
  static constexpr std::string_view kMagic = "$$$___magic___$$$";
  std::string error = importer.GetErrorString();
  for (size_t at = error.find(kMagic); at != std::string::npos; at = error.find(kMagic, at)) {
    const bool with_extension =
        error.compare(at + kMagic.size(), format.size() + 1, "." + format) == 0;
    error.replace(at, kMagic.size() + (with_extension ? format.size() + 1 : 0),
                  with_extension ? "the " + format + " file" : std::string("the file"));
  }
  // Its check of face indices, in the file's terms (a vertex count that lies, a broken face).
  static const std::regex kIndexOutOfRange(
      R"(aiMesh::mFaces\[(\d+)\]::mIndices\[\d+\] is out of range)");
  std::smatch match;
  // An upload is one file: a glTF whose buffers or images live beside it cannot be read.
  static const std::regex kReferencedFile(R"(could not open referenced file \"([^"]*)\")");
  if (std::regex_search(error, match, kReferencedFile)) {
    return "it refers to the file '" + match[1].str() +
           "' beside it, and an upload is one file: export a .glb, or a .gltf with its buffers "
           "embedded as data: URIs";
  }
  // Nothing the importer recognised (text with a mesh's extension).
  if (error.find("too small") != std::string::npos && format == "obj") {
    return "it holds no vertex ('v') or face ('f') lines";
  }
  if (std::regex_search(error, match, kIndexOutOfRange)) {
    return "face " + match[1].str() +
           " (counting from 0) refers to a vertex the file does not have: an index beyond its "
           "vertex count";
  }
  return error;
}

// The format a file's first bytes name, where they name one: "ply", "glb", "gltf", "off";
// empty for OBJ, STL and anything else.
std::string FormatByContent(std::string_view bytes) {
  if (bytes.substr(0, 3) == "\xEF\xBB\xBF") bytes.remove_prefix(3);  // a UTF-8 byte order mark
  if (bytes.substr(0, 4) == "glTF") return "glb";
  const size_t first = bytes.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return "";
  const std::string_view text = bytes.substr(first);
  if (text.substr(0, 3) == "ply" && (text.size() == 3 || text[3] == '\n' || text[3] == '\r')) {
    return "ply";
  }
  if (text.substr(0, 3) == "OFF") return "off";
  if (text[0] == '{') return "gltf";
  return "";
}

}  // namespace

absl::StatusOr<ImportedMesh> ImportMesh(std::string_view bytes, const MeshImportOptions& options) {
  if (bytes.empty()) return absl::InvalidArgumentError("mesh file is empty (0 bytes)");
  const std::string format = absl::AsciiStrToLower(options.format);
  const auto& formats = SupportedMeshFormats();
  if (std::find(formats.begin(), formats.end(), format) == formats.end()) {
    return absl::InvalidArgumentError(absl::StrCat("unsupported mesh format '", options.format,
                                                   "'; accepted: ", absl::StrJoin(formats, ", ")));
  }
  if (!(options.scale_to_m > 0) || !std::isfinite(options.scale_to_m)) {
    return absl::InvalidArgumentError(
        absl::StrCat("scale_to_m must be a positive finite number; got ", options.scale_to_m));
  }
  // assimp reads a file by its content when the named reader declines it: a PLY sent as "gltf"
  // would pass by the PLY checks below (and hang assimp's PLY reader, found by fuzzing).
  if (const std::string by_content = FormatByContent(bytes);
      !by_content.empty() && by_content != format) {
    return absl::InvalidArgumentError(absl::StrCat("the file is a ", by_content,
                                                   " file by its content but was sent as ", format,
                                                   "; send it as ", by_content));
  }
  if (format == "off") {
    absl::Status s = CheckOffIndices(bytes);
    if (!s.ok()) return s;
  }
  if (format == "ply") {
    absl::Status s = CheckPlyHeader(bytes);
    if (!s.ok()) return s;
  }
  if (format == "gltf") {
    absl::Status s = CheckGltfJson(bytes, format);
    if (!s.ok()) return s;
  }
  if (format == "glb") {
    absl::Status s = CheckGlbJson(bytes);
    if (!s.ok()) return s;
  }

  int obj_line_faces = 0;
  std::string filtered;
  if (format == "obj") {
    filtered = WithoutObjLineFaces(bytes, obj_line_faces);
    if (obj_line_faces > 0) bytes = filtered;
  }

  Assimp::Importer importer;
  // Keep only triangles and polygons; lines and points are counted and skipped by us.
  const unsigned flags = aiProcess_Triangulate | aiProcess_ValidateDataStructure;
  const aiScene* scene = nullptr;
  try {
    scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), flags, format.c_str());
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("could not parse ", format, " file: ", e.what()));
  }
  if (scene == nullptr || scene->mRootNode == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat("could not parse ", format, " file: ", ImporterError(importer, format)));
  }

  ImportedMesh out;
  out.skipped_primitives = obj_line_faces;
  // Reserve once: growing vectors of millions of corners costs more than the parse.
  size_t total_vertices = 0, total_faces = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    total_vertices += scene->mMeshes[m]->mNumVertices;
    total_faces += scene->mMeshes[m]->mNumFaces;
  }
  // Before anything is collected: the importer's scene is the only copy so far.
  if (total_faces > options.max_faces || total_vertices > options.max_vertices) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh has ", total_vertices, " vertices and ", total_faces, " faces; at most ",
        options.max_vertices, " vertices and ", options.max_faces, " faces are accepted"));
  }
  out.mesh.vertices.reserve(total_vertices);
  out.mesh.faces.reserve(total_faces);
  bool bad_index = false;
  bool non_finite = false;
  CollectTriangles(*scene, *scene->mRootNode, aiMatrix4x4(), out, bad_index, non_finite);
  if (bad_index) {
    return absl::InvalidArgumentError(
        "mesh has a face whose vertex index is out of range of its vertex list");
  }
  if (non_finite) {
    return absl::InvalidArgumentError("mesh has NaN or infinite vertex coordinates");
  }
  if (out.mesh.faces.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh has no faces (", out.skipped_primitives,
                     " lines or points were skipped); a mesh needs triangles or polygons"));
  }
  if (out.mesh.faces.size() > options.max_faces) {
    return absl::InvalidArgumentError(absl::StrCat("mesh has ", out.mesh.faces.size(),
                                                   " triangles; at most ", options.max_faces,
                                                   " are accepted"));
  }
  for (Eigen::Vector3d& v : out.mesh.vertices) v *= options.scale_to_m;

  // Relative to the size, so that millimetre and metre meshes drop the same slivers.
  const double diagonal = ComputeBoundingBox(out.mesh.vertices).Diagonal();
  const double min_area = 1e-14 * diagonal * diagonal;
  out.cleanup = WeldAndDropDegenerate(out.mesh, min_area);
  if (out.mesh.faces.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh has zero area: all ", out.input_triangles, " triangles are degenerate"));
  }
  const BoundingBox box = ComputeBoundingBox(out.mesh.vertices);
  const double largest_side = box.Extent().maxCoeff();
  if (largest_side > options.max_extent_m) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh is ", largest_side, " m across after scaling by ", options.scale_to_m, "; at most ",
        options.max_extent_m, " m is accepted (wrong --units or --scale?)"));
  }
  if (box.Diagonal() < options.min_extent_m) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh is ", box.Diagonal(), " m across after scaling by ", options.scale_to_m,
        "; at least ", options.min_extent_m, " m is needed (wrong --units or --scale?)"));
  }
  if (out.skipped_primitives > 0) {
    out.warnings.push_back(
        absl::StrCat("skipped ", out.skipped_primitives, " line or point primitives"));
  }
  const int dropped = out.cleanup.dropped_degenerate_faces + out.cleanup.dropped_duplicate_faces;
  if (dropped > 0) {
    out.warnings.push_back(absl::StrCat("dropped ", out.cleanup.dropped_degenerate_faces,
                                        " degenerate and ", out.cleanup.dropped_duplicate_faces,
                                        " duplicate faces"));
  }
  return out;
}

std::string WritePlyBinary(const TriangleMesh& mesh, std::string_view vertex_labels) {
  const bool labelled = !vertex_labels.empty();
  assert(!labelled || vertex_labels.size() == mesh.vertices.size());
  std::string out =
      absl::StrCat("ply\nformat binary_little_endian 1.0\nelement vertex ", mesh.vertices.size(),
                   "\nproperty float x\nproperty float y\nproperty float z\n",
                   labelled ? "property uchar label\n" : "", "element face ", mesh.faces.size(),
                   "\nproperty list uchar int vertex_indices\nend_header\n");
  out.reserve(out.size() + mesh.vertices.size() * 13 + mesh.faces.size() * 13);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& v = mesh.vertices[i];
    const float xyz[3] = {static_cast<float>(v.x()), static_cast<float>(v.y()),
                          static_cast<float>(v.z())};
    out.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
    if (labelled) out.push_back(vertex_labels[i]);
  }
  for (const Eigen::Vector3i& f : mesh.faces) {
    out.push_back(3);
    const int32_t idx[3] = {f[0], f[1], f[2]};
    out.append(reinterpret_cast<const char*>(idx), sizeof idx);
  }
  return out;
}

}  // namespace afford
