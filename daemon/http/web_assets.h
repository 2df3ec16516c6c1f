// The operator page's files (web/*.html|js|css), embedded in the binary at build time by
// web/embed_assets.cmake: the page works on a rig with no network, and nothing is read from disk.
#pragma once
#include <cstddef>
#include <span>
#include <string_view>

namespace flarerig {

struct WebAsset {
  std::string_view path;          // "/index.html", "/app.js", ...
  std::string_view content_type;  // "text/html; charset=utf-8", ...
  std::string_view body;
};

std::span<const WebAsset> web_assets();
const WebAsset* find_web_asset(std::string_view path);

}  // namespace flarerig
