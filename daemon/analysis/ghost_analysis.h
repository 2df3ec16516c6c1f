// Ghost analysis of one capture: light sources, ghost candidates (in the flare layer of a pair, or in a
// whole frame), the fitted optical centre, each ghost's source, ratio k and line distance, and the
// centrosymmetry score. What `flarerig ghosts analyze` prints and the catalogue stores per capture.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "daemon/analysis/ghost_candidates.h"
#include "daemon/analysis/ghost_model.h"
#include "daemon/analysis/light_sources.h"
#include "drivers/core/error.h"

namespace flarerig {

struct GhostAnalysisOptions {
  LightSourceOptions sources;
  int max_ghost_sources = 12;      // the brightest (clipped first) sources the model gives ghosts to
  bool reject_sharp_edged = true;  // single frames: sharp-edged blobs (lit windows) are the scene, not ghosts
  bool median_prefilter =
      true;  // single frames: candidates are searched after an 11 px median (small lit windows gone)
  // Pairs: blobs are searched on the layer in units of its noise (each frame's shot + read noise model),
  // so the shot noise of bright windows left in flare - GT is not taken for ghosts. Off: the plain layer.
  bool noise_whitened_pair = true;
  GhostCandidateOptions candidates;
  GhostModelOptions model;
};

struct GhostAnalysis {
  std::string mode;  // "image" | "pair"
  cv::Size size;
  std::vector<LightSource> sources;
  std::vector<GhostCandidate> candidates;
  std::vector<int>
      ghost_sources;    // indices into `sources`: those bright enough to have ghosts (the clipped ones when any is)
  int scene_blobs = 0;  // candidates set aside as sharp-edged (lit windows), not given to the model
  GhostModelFit fit;    // its ghosts' candidate and source indices are into `candidates` and `sources`
  double elapsed_ms = 0;
};

// A whole frame (linear BGR or grey): candidates are the frame's blobs less the sharp-edged ones (lit
// windows); ghosts must belong to a family of the joint model shared by two or more sources.
Result<GhostAnalysis> analyze_ghosts_image(const cv::Mat& linear, const GhostAnalysisOptions& options = {});
// A pair: candidates come from the flare layer max(flare - gt, 0), sources from the flare frame.
Result<GhostAnalysis> analyze_ghosts_pair(const cv::Mat& gt_linear, const cv::Mat& flare_linear,
                                          const GhostAnalysisOptions& options = {});

nlohmann::json to_json(const GhostAnalysis& analysis);

}  // namespace flarerig
