// Reflective templates from the captured dataset (catalog:ROOT): the ghosts one light source made in one
// capture of an accepted pair, as its stored ghost analysis found them (`flarerig ghosts analyze --capture`
// on a frame, or `--pair` on a flare layer max(flare - GT, 0)), cut out of that layer in linear light. Each ghost becomes a sprite with its measured
// ratio k, turned into the template's frame (x along c - s, the centrosymmetric line), so `rp` / `mrp`
// place it at c + k (c - s) for any new source and `r` places the whole strip as measured.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/catalog/synth_queries.h"
#include "daemon/synth/templates.h"

namespace flarerig::synth {

// `ghosts`: the rows of one (capture, source), all with the same centre and source. `layer`: what was
// analysed (the frame, or the pair's flare layer), CV_32FC3 linear. `neighbours`: every ghost of that
// analysis (any source): a sprite keeps only the pixels nearer its own ghost than any other. Errors: BadInput (the source sits on the centre: no line to place ghosts on).
Result<ReflectivePtr> reflective_from_ghosts(const std::vector<const CatalogGhost*>& ghosts,
                                             const std::vector<cv::Point2d>& neighbours, const cv::Mat& layer);

}  // namespace flarerig::synth
