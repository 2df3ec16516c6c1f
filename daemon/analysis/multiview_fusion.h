// Ghost-free ground truth without a NeRF (issue #15 part 4): register every view of a static scene to
// the reference (one homography for a distant scene, one per depth layer for near ones), predict each
// view's ghosts with the centrosymmetric model g = c + k (c - s) (the lens's centre and ratios, fitted
// on the sequence or given), mask them, and fuse the registered,
// unmasked views per pixel with a robust estimator: the reference view without its reflective ghosts,
// plus how many views each pixel was fused from.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "daemon/analysis/ghost_analysis.h"
#include "daemon/analysis/view_registration.h"
#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

struct FusionView {
  std::string name;                          // names the view in messages (a path, "view 3")
  cv::Mat linear;                            // CV_32FC1 or CV_32FC3, 1.0 = white level; every view the same size
  std::optional<ExposureSettings> settings;  // when known, every view's must equal the reference's
};

enum class FusionEstimator { Median, TrimmedMean };
const char* to_string(FusionEstimator estimator);

// One ghost of the lens: its ratio and disc radius (the same for every source, by the model).
struct GhostRatio {
  double k = 0;
  double radius_px = 0;
};

// The lens's ghost geometry: the optical centre (image coordinates, the same in every view: it is the
// camera's) and its ratios.
struct GhostLensModel {
  cv::Point2d centre;
  std::vector<GhostRatio> ratios;
};

struct MultiviewFusionOptions {
  FusionEstimator estimator = FusionEstimator::Median;
  double trim_fraction = 0.25;      // trimmed mean: this fraction of the values dropped at each end
  double mask_radius_factor = 1.3;  // a predicted ghost masks a disc of radius factor x its radius + margin
  double mask_margin_px = 4;
  // true: every pixel is the robust estimate of the unmasked views (the reference is one of them);
  // false: the reference is kept wherever it is not masked, the estimate only fills its ghosts.
  bool fuse_everywhere = true;
  // Pixels no view sees unmasked (support 0; the reference is masked there, so it holds a predicted
  // ghost): false keeps the reference; true takes the plain robust stack of every registered view
  // (no masks), which removes a ghost two other views do not share. Support stays 0 either way.
  // Default true: on the sim's V = 3 sequences it leaves 0.8 % of the ghost excess instead of 12 %.
  bool unsupported_from_plain_stack = true;
  std::optional<GhostLensModel> lens;  // known (e.g. from `ghosts analyze` of a ghost-free pair); else fitted
  // registration.max_layers: 1 (default) one homography per view, right for a distant scene; > 1 a
  // homography per depth layer where the scene has near layers with parallax (layered_registration.h).
  ViewRegistrationOptions registration;
  GhostAnalysisOptions analysis;  // the fit of the lens model on the sequence
};

struct PredictedGhost {
  cv::Point2d at;  // in the view's own pixel coordinates
  double radius_px = 0;
  double k = 0;
};

struct FusionViewReport {
  std::string name;
  ViewRegistration registration;
  std::vector<PredictedGhost> ghosts;
  double masked_fraction = 0;  // of the reference frame, after registration
};

struct MultiviewFusion {
  cv::Mat fused;           // like the reference (type and channels)
  cv::Mat support;         // CV_8U: how many views each pixel was fused from (0: the reference kept)
  cv::Mat reference_mask;  // CV_8U, 255: the reference's predicted ghosts
  int reference = 0;
  FusionEstimator estimator = FusionEstimator::Median;
  int max_layers = 1;  // the registration's (per view: FusionViewReport::registration.layer_count())
  GhostLensModel lens;
  std::string lens_source;  // "given", "fitted (point)", "fitted (line)", "none"
  std::string note;         // why the lens model is weak or absent
  std::vector<FusionViewReport> views;
  long unsupported_pixels = 0;  // support 0: no view saw the pixel unmasked (reference kept)
  double mean_support = 0;
  double elapsed_ms = 0;
};

Result<MultiviewFusion> fuse_views(const std::vector<FusionView>& views, int reference,
                                   const MultiviewFusionOptions& options = {});

nlohmann::json to_json(const MultiviewFusion& fusion);

}  // namespace flarerig
