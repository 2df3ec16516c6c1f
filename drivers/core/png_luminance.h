// A PNG's linear luminance, decoded row by row with libpng: in memory the frame's float luminance and
// one row of samples, never the whole colour image (OpenCV's decode of a 16-bit RGB PNG holds 6 B/px and
// its float copy 12 B/px more, before the luminance's 4). The static check reads PNGs this way.
#pragma once
#include <filesystem>

#include "drivers/core/error.h"
#include "drivers/core/image_io.h"

namespace flarerig {

// CV_32FC1, Rec. 709 weights on linear RGB: 8-bit samples are sRGB-decoded first, 16-bit ones are linear
// (1.0 = 65535), as load_linear_image() reads them; alpha is dropped, a palette expanded. Equal to
// to_luminance(load_linear_image(path)->linear) to float rounding. Errors: NotFound, BadInput (not a PNG,
// corrupt), Unsupported for an interlaced PNG (Adam7 needs the whole image: decode it whole instead).
Result<LoadedImage> load_png_luminance(const std::filesystem::path& path);

// True when the file starts with the PNG signature.
bool is_png(const std::filesystem::path& path);

}  // namespace flarerig
