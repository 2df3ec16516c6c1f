#include "drivers/core/image_size.h"

#include <libraw/libraw.h>

#include "drivers/core/image_io.h"
#include "drivers/core/image_limits.h"

namespace flarerig {

Result<cv::Size> image_size_of(const std::filesystem::path& path) {
  if (auto s = check_image_input(path); !s) return std::unexpected(s.error());
  auto header = read_image_header(path);
  if (!header) return std::unexpected(header.error());
  if (*header) return cv::Size(static_cast<int>((*header)->width), static_cast<int>((*header)->height));
  LibRaw raw;
  if (raw.open_file(path.c_str()) == LIBRAW_SUCCESS) {
    const auto& sz = raw.imgdata.sizes;
    if (sz.width > 0 && sz.height > 0) {
      // dcraw_process() turns the image by the orientation flag: 5 and 6 are the quarter turns.
      const bool turned = sz.flip == 5 || sz.flip == 6;
      return turned ? cv::Size(sz.height, sz.width) : cv::Size(sz.width, sz.height);
    }
  }
  auto img = load_linear_image(path);
  if (!img) return std::unexpected(img.error());
  return img->linear.size();
}

}  // namespace flarerig
