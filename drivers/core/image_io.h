// Reading images into linear float data (PNG/TIFF/JPEG via OpenCV, camera RAW via LibRaw) and writing PNGs.
#pragma once
#include <filesystem>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

struct LoadedImage {
  cv::Mat linear;          // CV_32FC1 or CV_32FC3 (BGR), 1.0 = white level of the source format
  int source_bit_depth = 0;
  bool was_raw = false;
  bool was_srgb_encoded = false;  // 8-bit images are assumed sRGB-encoded and are linearised
};

// Loads and linearises an image. Errors: NotFound, BadInput (unreadable, corrupt, empty).
Result<LoadedImage> load_linear_image(const std::filesystem::path& path);

// Luminance (Rec. 709 weights) of a linear image, CV_32FC1.
cv::Mat to_luminance(const cv::Mat& linear);

// Writes a linear [0,1] image as a 16-bit PNG (values clipped), as-is (no transfer curve).
Status write_png16(const std::filesystem::path& path, const cv::Mat& linear);
// Writes an 8-bit PNG for people to look at (sRGB-encoded unless the image is already 8-bit).
Status write_png8_srgb(const std::filesystem::path& path, const cv::Mat& linear);

}  // namespace flarerig
