// What an image file must pass before and after it is decoded (#16.5-7): it is a regular file (a directory
// or a device is named as such), its header's size is within the pixel limit (read with libpng / libtiff /
// libjpeg before anything is decoded, so a decompression bomb costs a header read, not gigabytes), and the
// decoded pixels are finite (a NaN or Inf in a float TIFF is refused, never averaged into a verdict).
//
// The limit: $FLARERIG_MAX_IMAGE_PIXELS (a pixel count, e.g. 400000000), else kDefaultMaxImagePixels —
// room for the largest camera sensors (~150 MP) with margin. Formats other than PNG / TIFF / JPEG are left
// to OpenCV's own limits (OPENCV_IO_MAX_IMAGE_PIXELS, 2^30 pixels).
#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

inline constexpr std::uint64_t kDefaultMaxImagePixels = 250'000'000;

struct ImageHeader {
  std::string format;  // "PNG", "TIFF", "JPEG"
  std::uint64_t width = 0, height = 0;
  int channels = 0, bits_per_sample = 0;
};

// $FLARERIG_MAX_IMAGE_PIXELS when it is a positive integer, else kDefaultMaxImagePixels.
std::uint64_t max_image_pixels();

// The header of a PNG, TIFF or JPEG file; nullopt for other formats; BadInput for a corrupt header.
Result<std::optional<ImageHeader>> read_image_header(const std::filesystem::path& path);

// Before decoding: NotFound ("no such file"), BadInput for a directory / device / FIFO / socket, for a
// corrupt header, or for a size above max_image_pixels().
Status check_image_input(const std::filesystem::path& path);

// After decoding: BadInput naming how many pixels are NaN or infinite, and where the first one is.
Status check_finite_pixels(const cv::Mat& image, const std::filesystem::path& path);

}  // namespace flarerig
