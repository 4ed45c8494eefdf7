#pragma once
// Where the real test data lives: $AFFORD_SHARED_DATA, else ../shared/data beside the source
// tree. The including target defines AFFORD_SOURCE_DIR.

#include <cstdlib>
#include <filesystem>

namespace afford::testing {

inline std::filesystem::path SharedDataDir() {
  if (const char* env = std::getenv("AFFORD_SHARED_DATA"); env && *env) return env;
  return std::filesystem::path(AFFORD_SOURCE_DIR) / ".." / "shared" / "data";
}

}  // namespace afford::testing
