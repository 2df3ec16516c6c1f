// Decoding for the static check (check_static_at_reduction is in static_check.cpp with the check itself).
#include "daemon/analysis/static_check_input.h"

namespace flarerig {

Result<LoadedImage> load_for_static_check(const std::filesystem::path& path) {
  auto img = load_linear_image(path, DecodeOptions{1, true});
  if (!img) return std::unexpected(img.error());
  return std::move(img->image);
}

}  // namespace flarerig
