// Ghost analysis (issue #15): detection figures on decentred sim frames and the time per 24 MP view.
#pragma once
#include <string>

namespace flarerig::bench {

// `frames` sim frames per condition (1 MP whole frames, 1 MP pair flare layers), then one 24 MP frame.
void ghost_bench(int frames, bool with_24mp);

// Issue #28: whole textured sim night frames (1-6 sources, near-collinear ones, ghosts 0.3-10 % of
// white), pairs and single frames: recall, precision, centre error and its sigma, time.
// With `dump_dir`, every frame's GT, flare frame, pair overlay and analysis JSON (with the truth) are written
// there (`flarerig_bench --only ghosts --ghost-dump DIR`): what the table counts, to look at.
// `plain_layer`: the pair search on flare - GT as it is (the baseline before the noise-whitened search).
void ghost_scene_bench(int frames_per_cell, const std::string& dump_dir = "", bool plain_layer = false);
// Issue #28 part 5: the ghost flow of Fig. 7b, measured by the analysis on a multi-view sim sequence.
void ghost_flow_bench();

}  // namespace flarerig::bench
