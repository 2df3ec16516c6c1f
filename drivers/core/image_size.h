// The pixel size an image decodes to, without decoding it: the header of a PNG / TIFF / JPEG, LibRaw's
// size table of a camera RAW (no unpack, no demosaic). What a shot's catalogue row records while its
// pixels are decoded later, on the analysis thread (the capture loop never waits for a decode).
#pragma once
#include <filesystem>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

// Width x height as load_linear_image() would return them (a RAW's orientation flag applied). Formats
// with no cheap header are decoded once. Errors: NotFound, BadInput (unreadable, corrupt).
Result<cv::Size> image_size_of(const std::filesystem::path& path);

}  // namespace flarerig
