// What the static check reads, decoded the way it reads it: the engine's analysis thread can call
// load_for_static_check() for both frames instead of a full colour decode, then check_static().
#pragma once
#include <filesystem>

#include "daemon/analysis/static_check.h"
#include "drivers/core/image_io.h"

namespace flarerig {

// The frame's linear luminance (CV_32FC1) at full resolution: a JPEG is decoded as luma only (no chroma
// upsampling or colour conversion: ~2.8x faster than the colour decode at 24 MP), other formats in
// colour and reduced to luminance. Not at a reduced size: a 1/2 decode doubles the check's error at
// 24 MP (0.019 -> 0.043 px, bench/RESULTS.md "#13 part 2, session 6"). Errors as load_linear_image().
Result<LoadedImage> load_for_static_check(const std::filesystem::path& path);

// The check on frames decoded at 1/reduce of the full resolution (load_linear_image(path, {reduce})):
// every length in the result (shift, sigma, tiles, sources, regions, the flare mask) in full-resolution
// pixels, the verdict against the limits in full-resolution pixels. check_static() is reduce 1.
Result<StaticCheckResult> check_static_at_reduction(const cv::Mat& gt, const cv::Mat& flare, int reduce,
                                                    const StaticCheckOptions& options = {},
                                                    const ExposureSettings* gt_settings = nullptr,
                                                    const ExposureSettings* flare_settings = nullptr);

}  // namespace flarerig
