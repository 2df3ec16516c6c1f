// A PNG a person reads at a glance: the aligned GT/flare difference, flare region and scene-change
// regions outlined, every tile with its own shift as an exaggerated arrow (used / rejected / no peak), a
// legend, the measured motion and the verdict written on it.
#pragma once
#include <opencv2/core.hpp>

#include "daemon/analysis/static_check.h"

namespace flarerig {

// 8-bit BGR image: grey = GT structure, orange = light the flare frame adds, cyan = light it lost.
cv::Mat render_static_overlay(const cv::Mat& gt, const cv::Mat& flare, const StaticCheckResult& result);

}  // namespace flarerig
