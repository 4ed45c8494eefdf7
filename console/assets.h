#pragma once
// The console's static files (console/web/ and three.js), built into the binary by
// console/embed_assets.cc so that affordd serves them with nothing to install beside it.

#include <cstddef>
#include <string_view>

namespace afford {

struct ConsoleAsset {
  std::string_view path;  // as served: "index.html", "app.js", "three/three.module.js", ...
  std::string_view body;
};

// The asset at `path`, or null.
const ConsoleAsset* FindConsoleAsset(std::string_view path);

// "text/html; charset=utf-8", "text/javascript", ... by the path's extension.
const char* ContentTypeOf(std::string_view path);

}  // namespace afford
