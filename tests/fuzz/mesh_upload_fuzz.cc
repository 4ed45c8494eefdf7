// Fuzz target: a mesh upload through the child-process boundary, as the server analyses every
// upload (IsolatedAnalyser: files to a private folder, fork and exec of affordd-analyse under
// its limits, the answer read back). Input as mesh_import's: one byte choosing the format, then
// the file. Whatever the child does with it, the caller must get an answer in the service's
// terms and a mesh it can use: OK with every face's corners in range, INVALID_ARGUMENT or
// RESOURCE_EXHAUSTED. Anything else (INTERNAL: the boundary lost the answer) aborts.
// Slower than mesh_import (a process per input): that target searches the importer, this one
// the boundary.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "service/isolated_analysis.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size) {
  if (size < 1) return 0;
  static const char* kFormats[] = {"obj", "ply", "stl", "off", "gltf", "glb"};
  static const afford::UploadAnalyser analyse = [] {
    afford::IsolationOptions isolation;
    isolation.helper_path = AFFORD_ANALYSE_PATH;
    isolation.memory_mb = 1024;
    isolation.timeout_s = 5;  // within the fuzzers' 10 s per input
    return afford::IsolatedAnalyser(isolation);
  }();
  afford::UploadAnalysisOptions options;
  options.format = kFormats[bytes[0] % 6];
  options.max_faces = 100'000;
  options.max_vertices = 300'000;
  const absl::StatusOr<afford::UploadAnalysis> analysis =
      analyse(std::string_view(reinterpret_cast<const char*>(bytes + 1), size - 1), options);
  if (analysis.ok()) {
    const afford::TriangleMesh& mesh = analysis->mesh;
    for (const Eigen::Vector3i& face : mesh.faces) {
      for (int k = 0; k < 3; ++k) {
        if (face[k] < 0 || static_cast<size_t>(face[k]) >= mesh.vertices.size()) std::abort();
      }
    }
  } else if (analysis.status().code() != absl::StatusCode::kInvalidArgument &&
             analysis.status().code() != absl::StatusCode::kResourceExhausted) {
    std::abort();
  }
  return 0;
}
