#include "core/geometry/mesh_colours.h"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include "absl/strings/ascii.h"
#include "core/base/status_macros.h"
#include "core/geometry/file_vertices.h"
#include "core/geometry/texture_image.h"

namespace afford {
namespace {

std::optional<TextureImage> DecodeTexture(const aiTexture& t) {
  TextureImage out;
  if (t.mHeight > 0) {  // uncompressed, BGRA texels
    if (t.mWidth > kMaxTextureSide || t.mHeight > kMaxTextureSide) return std::nullopt;
    out.width = static_cast<int>(t.mWidth);
    out.height = static_cast<int>(t.mHeight);
    for (size_t i = 0; i < static_cast<size_t>(t.mWidth) * t.mHeight; ++i)
      out.texels.push_back({t.pcData[i].r, t.pcData[i].g, t.pcData[i].b});
    return out;
  }
  return DecodeTextureImage(reinterpret_cast<const unsigned char*>(t.pcData), t.mWidth);
}

Rgb Scaled(const Rgb& c, const aiColor4D& factor) {
  auto channel = [](uint8_t v, float f) {
    return static_cast<uint8_t>(std::clamp(std::lround(v * static_cast<double>(f)), 0L, 255L));
  };
  return {channel(c.r, factor.r), channel(c.g, factor.g), channel(c.b, factor.b)};
}

// Each vertex of the file's meshes, placed as ImportMesh places it, with its colour; false
// when a mesh has no colour of its own (see the header).
bool CollectColouredVertices(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                             FileVertices& out) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  for (unsigned m = 0; m < node.mNumMeshes; ++m) {
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[m]];
    const aiMaterial* material =
        mesh.mMaterialIndex < scene.mNumMaterials ? scene.mMaterials[mesh.mMaterialIndex] : nullptr;
    aiColor4D factor(1, 1, 1, 1);
    bool factor_set = false;
    std::optional<TextureImage> texture;
    if (material != nullptr && material->GetName() != aiString(AI_DEFAULT_MATERIAL_NAME)) {
      factor_set = material->Get(AI_MATKEY_BASE_COLOR, factor) == AI_SUCCESS ||
                   material->Get(AI_MATKEY_COLOR_DIFFUSE, factor) == AI_SUCCESS;
      // glTF's default factor is white: it says nothing of the surface's colour.
      if (factor.r == 1 && factor.g == 1 && factor.b == 1) factor_set = false;
      aiString path;
      if (mesh.HasTextureCoords(0) &&
          (material->GetTexture(aiTextureType_BASE_COLOR, 0, &path) == AI_SUCCESS ||
           material->GetTexture(aiTextureType_DIFFUSE, 0, &path) == AI_SUCCESS)) {
        if (const aiTexture* embedded = scene.GetEmbeddedTexture(path.C_Str()))
          texture = DecodeTexture(*embedded);
      }
    }
    if (!mesh.HasVertexColors(0) && !texture && !factor_set) return false;
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D p = transform * mesh.mVertices[v];
      out.positions.emplace_back(p.x, p.y, p.z);
      Rgb colour{255, 255, 255};
      if (mesh.HasVertexColors(0)) {
        const aiColor4D& c = mesh.mColors[0][v];
        auto byte = [](float x) {
          return static_cast<uint8_t>(std::clamp(std::lround(x * 255.0), 0L, 255L));
        };
        colour = {byte(c.r), byte(c.g), byte(c.b)};
      } else if (texture) {
        colour = texture->At(mesh.mTextureCoords[0][v].x, mesh.mTextureCoords[0][v].y);
      }
      out.colours.push_back(Scaled(colour, factor));
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) {
    if (!CollectColouredVertices(scene, *node.mChildren[c], transform, out)) return false;
  }
  return true;
}

}  // namespace

absl::StatusOr<std::vector<Rgb>> VertexColours(std::string_view mesh_bytes,
                                               std::string_view format_in, double scale_to_m,
                                               const TriangleMesh& mesh) {
  const std::string format = absl::AsciiStrToLower(std::string(format_in));
  FileVertices file;
  if (format == "ply") {
    ASSIGN_OR_RETURN(file, ReadPlyVertices(mesh_bytes, ""));
  } else if (format == "obj") {
    file = ReadObjVertices(mesh_bytes);
  } else if (format == "glb" || format == "gltf") {
    // The bytes passed ImportMesh (and its checks before assimp) already.
    Assimp::Importer importer;
    const aiScene* scene = nullptr;
    try {
      scene = importer.ReadFileFromMemory(mesh_bytes.data(), mesh_bytes.size(),
                                          aiProcess_Triangulate, format.c_str());
    } catch (const std::exception&) {
      scene = nullptr;
    }
    if (scene == nullptr || scene->mRootNode == nullptr ||
        !CollectColouredVertices(*scene, *scene->mRootNode, aiMatrix4x4(), file)) {
      return std::vector<Rgb>{};
    }
  } else {
    return std::vector<Rgb>{};
  }
  if (file.colours.empty() || file.colours.size() != file.positions.size())
    return std::vector<Rgb>{};
  ASSIGN_OR_RETURN(const std::vector<int> file_vertex,
                   MatchFileVertices(file.positions, scale_to_m, mesh));
  std::vector<Rgb> colours(mesh.vertices.size());
  for (size_t v = 0; v < colours.size(); ++v) colours[v] = file.colours[file_vertex[v]];
  return colours;
}

}  // namespace afford
