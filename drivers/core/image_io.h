// Reading images into linear float data (PNG/TIFF/JPEG via OpenCV, camera RAW via LibRaw) and writing PNGs.
#pragma once
#include <filesystem>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

struct LoadedImage {
  cv::Mat linear;  // CV_32FC1 or CV_32FC3 (BGR), 1.0 = white level of the source format
  int source_bit_depth = 0;
  bool was_raw = false;
  bool was_srgb_encoded = false;  // 8-bit images are assumed sRGB-encoded and are linearised
};

// Loads and linearises an image. Errors: NotFound, BadInput (unreadable, corrupt, empty).
Result<LoadedImage> load_linear_image(const std::filesystem::path& path);

// A reduced decode: the image at 1/reduce of its size (reduce 1, 2, 4 or 8), decoded at that size where
// the codec can (JPEG: libjpeg's DCT scaling; camera RAW: LibRaw's half_size, 2x2 photosites per pixel,
// then block means for 4 and 8), otherwise decoded whole and block-averaged. `gray` asks for one
// luminance channel (JPEG then skips the colour conversion; a PNG is decoded row by row, png_luminance.h). `reduce` is the factor actually applied
// (1 when the image is smaller than 64 px at the asked factor).
struct DecodeOptions {
  int reduce = 1;
  bool gray = false;
};
struct ReducedImage {
  LoadedImage image;
  int reduce = 1;
};
Result<ReducedImage> load_linear_image(const std::filesystem::path& path, const DecodeOptions& options);

// Luminance (Rec. 709 weights) of a linear image, CV_32FC1.
cv::Mat to_luminance(const cv::Mat& linear);

// Writes a linear [0,1] image as a 16-bit PNG (values clipped), as-is (no transfer curve).
Status write_png16(const std::filesystem::path& path, const cv::Mat& linear);
// Writes an 8-bit PNG for people to look at (sRGB-encoded unless the image is already 8-bit).
Status write_png8_srgb(const std::filesystem::path& path, const cv::Mat& linear);

}  // namespace flarerig
