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

#include "absl/strings/ascii.h"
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
  long nv = 0, nf = 0;
  if (std::sscanf(std::string(line).c_str(), "%ld %ld", &nv, &nf) != 2) return absl::OkStatus();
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

// assimp's PLY reader loops forever on some malformed headers (an element count that is not
// a number); the header is small, so it is checked here first.
absl::Status CheckPlyHeader(std::string_view bytes) {
  const size_t end = bytes.substr(0, 1 << 16).find("end_header");
  if (bytes.substr(0, 3) != "ply" || end == std::string_view::npos) {
    return absl::InvalidArgumentError(
        "could not parse ply file: it must start with 'ply' and have an 'end_header' line "
        "within its first 64 KiB");
  }
  bool has_format = false;
  for (absl::string_view line : absl::StrSplit(absl::string_view(bytes.data(), end), '\n')) {
    const std::vector<std::string> words =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    if (words.empty()) continue;
    if (words[0] == "format") {
      has_format =
          words.size() >= 2 && (words[1] == "ascii" || words[1] == "binary_little_endian" ||
                                words[1] == "binary_big_endian");
    } else if (words[0] == "element") {
      uint64_t count = 0;
      if (words.size() != 3 || !absl::SimpleAtoi(words[2], &count)) {
        return absl::InvalidArgumentError(absl::StrCat("could not parse ply file: header line '",
                                                       std::string(line),
                                                       "' is not 'element NAME COUNT'"));
      }
    }
  }
  if (!has_format) {
    return absl::InvalidArgumentError(
        "could not parse ply file: no 'format ascii|binary_little_endian|binary_big_endian 1.0' "
        "line in the header");
  }
  return absl::OkStatus();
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
  if (format == "off") {
    absl::Status s = CheckOffIndices(bytes);
    if (!s.ok()) return s;
  }
  if (format == "ply") {
    absl::Status s = CheckPlyHeader(bytes);
    if (!s.ok()) return s;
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
        absl::StrCat("could not parse ", format, " file: ", importer.GetErrorString()));
  }

  ImportedMesh out;
  // Reserve once: growing vectors of millions of corners costs more than the parse.
  size_t total_vertices = 0, total_faces = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    total_vertices += scene->mMeshes[m]->mNumVertices;
    total_faces += scene->mMeshes[m]->mNumFaces;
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
