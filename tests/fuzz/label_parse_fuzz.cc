// Fuzz target: text an operator or a client hands the server to parse: per-vertex part label
// files (core/parts) and the tokens file (server/access).

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "core/parts/part_label_import.h"
#include "server/access.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size) {
  const std::string text(reinterpret_cast<const char*>(bytes), size);
  static const afford::TriangleMesh box = afford::MakeBox({0, 0, 0}, {0.1, 0.1, 0.1});
  static const std::string ply = afford::WritePlyBinary(box);
  afford::PartLabelSource source;
  source.kind = afford::PartLabelSource::Kind::kLabelFile;
  source.label_file = text;
  (void)afford::ImportPartLabels(ply, "ply", 1.0, box, source);
  (void)afford::ParseTokens(text);
  return 0;
}
