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
  GhostCandidateOptions candidates;
  GhostModelOptions model;
};

struct GhostAnalysis {
  std::string mode;  // "image" | "pair"
  cv::Size size;
  std::vector<LightSource> sources;
  std::vector<GhostCandidate> candidates;
  GhostModelFit fit;
  double elapsed_ms = 0;
};

// A whole frame (linear BGR or grey): ghosts must be explained by the model, so only ghost families
// shared by two or more sources count when there are three or more sources.
Result<GhostAnalysis> analyze_ghosts_image(const cv::Mat& linear, const GhostAnalysisOptions& options = {});
// A pair: candidates come from the flare layer max(flare - gt, 0), sources from the flare frame.
Result<GhostAnalysis> analyze_ghosts_pair(const cv::Mat& gt_linear, const cv::Mat& flare_linear, const GhostAnalysisOptions& options = {});

nlohmann::json to_json(const GhostAnalysis& analysis);

}  // namespace flarerig
