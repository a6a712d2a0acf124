// The browser viewer's static files (cli/viewer/), embedded at build time (cmake/EmbedViewer.cmake).
#pragma once
#include <cstddef>

namespace pbvr {

struct ViewerAsset {
  const char* path;         // "/", "/viewer.js", ...
  const char* contentType;
  const char* data;
  size_t size;
};

extern const ViewerAsset kViewerAssets[];  // ends with {nullptr, ...}

}  // namespace pbvr
