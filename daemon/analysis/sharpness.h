// How sharp a frame is, to tell a blurred view (camera shaken, focus lost) from its neighbours: the
// variance of the Laplacian of the frame's luminance, clipped at white (a source's glare is not detail)
// and smoothed by a 1 px Gaussian (the sensor noise of a night frame is not detail either), on a copy
// reduced to at most 1024 px. Only a ratio between views of one sequence means anything.
#pragma once
#include <opencv2/core.hpp>

namespace flarerig {

// Linear BGR or grey, any depth; 0 for an empty or flat frame.
double laplacian_sharpness(const cv::Mat& linear);

}  // namespace flarerig
