// A PNG of a ghost analysis: the frame (or flare layer) tone-mapped, each source's line through the
// fitted centre in its own colour, its ghosts circled in that colour and labelled with their family and
// the family's shared k (in the family's colour), candidates the model did not explain in grey, sharp-edged
// scene blobs in dark red, the centre as a cross, and the centre offset, its sigma, the score and one
// legend line per family (k, sigma, ghosts, sources) written on it.
#pragma once
#include <opencv2/core.hpp>

#include "daemon/analysis/ghost_analysis.h"

namespace flarerig {

// `linear`: what was analysed (the frame, or the pair's flare frame). 8-bit BGR out.
cv::Mat render_ghost_overlay(const cv::Mat& linear, const GhostAnalysis& analysis);

}  // namespace flarerig
