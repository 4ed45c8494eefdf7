#pragma once
// A texture image of a mesh (PNG or JPEG), decoded to sample at texture coordinates.

#include <cstddef>
#include <optional>
#include <vector>

#include "core/geometry/part_labels.h"

namespace afford {

// Images larger than this a side are not decoded (a texture is rarely above 8192 px; a header
// claiming more is refused before any memory is taken for it).
inline constexpr int kMaxTextureSide = 8192;

// Texels by rows from the top of the image.
struct TextureImage {
  int width = 0, height = 0;
  std::vector<Rgb> texels;
  // The texel at texture coordinates (u, v), v up (OBJ's, glTF's as assimp gives them);
  // repeated outside [0, 1], 1 itself is the last texel's far edge.
  Rgb At(double u, double v) const;
};

// The PNG or JPEG in `bytes`; none when it is neither, declares a side beyond
// kMaxTextureSide, or does not decode to the size it declares.
std::optional<TextureImage> DecodeTextureImage(const unsigned char* bytes, size_t size);

}  // namespace afford
