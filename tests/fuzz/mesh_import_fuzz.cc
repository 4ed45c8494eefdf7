// Fuzz target: mesh import (core/geometry) as the analysis child runs it for every upload.
// Input: one byte choosing the format (obj, ply, stl, off, gltf, glb), then the file.

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/geometry/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size) {
  if (size < 1) return 0;
  static const char* kFormats[] = {"obj", "ply", "stl", "off", "gltf", "glb"};
  afford::MeshImportOptions options;
  options.format = kFormats[bytes[0] % 6];
  options.max_faces = 100'000;
  options.max_vertices = 300'000;
  (void)afford::ImportMesh(std::string_view(reinterpret_cast<const char*>(bytes + 1), size - 1),
                           options);
  return 0;
}
