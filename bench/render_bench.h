// Sim rendering (#13 part 4): the splat renderer against the full-frame FFT reference, time and relative
// L1 error, per frame size, number of light sources and PSF width.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig::bench {

void render_bench(const std::vector<cv::Size>& sizes);

}  // namespace flarerig::bench
