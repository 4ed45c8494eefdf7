#include "core/geometry/mesh_colours.h"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstdint>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <string>

#include "absl/strings/ascii.h"
#include "core/base/status_macros.h"
#include "core/geometry/file_vertices.h"

namespace afford {
namespace {

constexpr int kMaxTextureSide = 8192;

// Width and height a PNG or JPEG declares, read without decoding; none for anything else.
std::optional<std::pair<int, int>> DeclaredImageSize(const unsigned char* p, size_t n) {
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto be16 = [&](size_t i) { return p[i] << 8 | p[i + 1]; };
  if (n >= 24 && std::equal(kPng, kPng + 8, p)) {
    auto be32 = [&](size_t i) {
      return static_cast<int64_t>(p[i]) << 24 | p[i + 1] << 16 | p[i + 2] << 8 | p[i + 3];
    };
    if (be32(16) > kMaxTextureSide || be32(20) > kMaxTextureSide) return std::make_pair(-1, -1);
    return std::make_pair(static_cast<int>(be32(16)), static_cast<int>(be32(20)));
  }
  if (n < 4 || p[0] != 0xFF || p[1] != 0xD8) return std::nullopt;
  // JPEG: the markers up to the first start of frame (SOF0..SOF15 but DHT, JPG and DAC).
  for (size_t i = 2; i + 9 < n;) {
    if (p[i] != 0xFF) return std::nullopt;
    const int marker = p[i + 1];
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC)
      return std::make_pair(be16(i + 7), be16(i + 5));
    i += 2 + be16(i + 2);
  }
  return std::nullopt;
}

// An image to sample, rows from the top.
struct Texture {
  int width = 0, height = 0;
  std::vector<Rgb> texels;
  Rgb At(double u, double v) const {  // assimp's texture coordinates: v up
    // Repeated outside [0, 1] (glTF's default); 1 itself is the last texel's edge.
    auto wrap = [](double t) { return t >= 0 && t <= 1 ? t : t - std::floor(t); };
    const int x = std::min(width - 1, static_cast<int>(wrap(u) * width));
    const int y = std::min(height - 1, static_cast<int>((1 - wrap(v)) * height));
    return texels[static_cast<size_t>(y) * width + x];
  }
};

std::optional<Texture> DecodeTexture(const aiTexture& t) {
  Texture out;
  if (t.mHeight > 0) {  // uncompressed, BGRA texels
    if (t.mWidth > kMaxTextureSide || t.mHeight > kMaxTextureSide) return std::nullopt;
    out.width = static_cast<int>(t.mWidth);
    out.height = static_cast<int>(t.mHeight);
    for (size_t i = 0; i < static_cast<size_t>(t.mWidth) * t.mHeight; ++i)
      out.texels.push_back({t.pcData[i].r, t.pcData[i].g, t.pcData[i].b});
    return out;
  }
  const auto* bytes = reinterpret_cast<const unsigned char*>(t.pcData);
  const std::optional<std::pair<int, int>> size = DeclaredImageSize(bytes, t.mWidth);
  if (!size || size->first <= 0 || size->second <= 0) return std::nullopt;
  cv::Mat image;
  try {
    image = cv::imdecode(std::vector<uchar>(bytes, bytes + t.mWidth), cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  if (image.empty() || image.cols != size->first || image.rows != size->second) return std::nullopt;
  out.width = image.cols;
  out.height = image.rows;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b& c = image.at<cv::Vec3b>(y, x);
      out.texels.push_back({c[2], c[1], c[0]});
    }
  }
  return out;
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
    std::optional<Texture> texture;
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
