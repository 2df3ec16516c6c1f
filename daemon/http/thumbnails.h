// The page's pictures, made once and kept in a cache under the dataset root (ROOT/.cache/thumbs, which
// `catalog verify`, reconcile and exports never look at: they list sessions/ and calibrations/ only):
//   c<ID>.jpg        a capture, sRGB JPEG, longest side <= 640 px
//   p<ID>-check.jpg  a pair's static check drawn as the overlay PNG draws it (aligned difference, tiles
//                    with their shifts, the motion and the verdict), longest side <= 1280 px
// Files are written to a temporary name and renamed, so a reader never sees half a JPEG.
#pragma once
#include <filesystem>
#include <mutex>

#include "daemon/catalog/catalog.h"

namespace flarerig {

inline constexpr int kThumbnailMaxSide = 640;
inline constexpr int kCheckImageMaxSide = 1280;

std::filesystem::path thumbnail_dir(const std::filesystem::path& root);  // ROOT/.cache/thumbs

class ThumbnailCache {
 public:
  // catalog_url: the rig's catalogue is on PostgreSQL (daemon/catalog/catalog_location.h); empty: ROOT/catalog.sqlite.
  explicit ThumbnailCache(std::filesystem::path root, std::string catalog_url = {})
      : root_(std::move(root)), catalog_url_(std::move(catalog_url)) {}
  // The cached file, made now if it is not there. NotFound for an unknown id or a missing capture file.
  Result<std::filesystem::path> capture_thumbnail(RowId capture_id);
  Result<std::filesystem::path> pair_check_image(RowId pair_id);
  const std::filesystem::path& root() const { return root_; }

 private:
  std::filesystem::path root_;
  std::string catalog_url_;
  // One maker of each kind at a time (a file is never made twice by two requests); a slow check picture
  // never holds up the thumbnails.
  std::mutex thumb_mutex_, check_mutex_;
};

}  // namespace flarerig
