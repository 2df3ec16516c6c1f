// Composition of one pair in linear light: background + scattering flares + reflective flares, with
// Flare7K's augmentations, given a plan (layout.h) and the templates it names.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "daemon/synth/backgrounds.h"
#include "daemon/synth/layout.h"
#include "daemon/synth/templates.h"

namespace flarerig::synth {

struct ComposeInputs {
  const PairPlan* plan = nullptr;
  cv::Mat background;  // at least size x size, as the background source gives it:
  PixelEncoding background_encoding = PixelEncoding::Display;  // 8U/16U encoded (decoded here) or linear CV_32FC3
  std::vector<ScatteringPtr> scattering;                       // one per plan source
  std::vector<ReflectivePtr> reflective;                       // one per plan reflective
  cv::Point2d centre;                                          // optical centre in output pixels
  int size = 512;
  bool keep_light_source = true;
  bool isp = false;  // ISP-aware composition (below)
};

// ISP-aware composition (Zhou et al., ICCV 2023): the flare is added to the scene-referred light and
// the camera's processing follows the addition. The background is unprocessed (display-linear ->
// scene-linear through the inverse tone curve), the flare added, then the auto exposure renormalises:
// exposure e = clamp(max(mean Y(clip(bg)), kDarkMean) / max(mean Y(clip(bg + flare)), kDarkMean), kMinExposure, 1)
// (the frame's metered mean stays what it was without the flare; a frame darker than kDarkMean is at the
// AE's longest exposure already, so only a flare lifting the mean above it pulls the exposure down), the
// sensor clips e (bg + flare) at white, and the tone curve
// (smoothstep, 3x^2 - 2x^3, as in Brooks et al.'s unprocessing) is applied once, to the sum. The GT is the
// same camera at the same exposure without the flare: tone(clip(e (bg (+ light source)))).
struct IspLaws {
  static constexpr double kMinExposure = 0.25;  // the AE pulls down at most two stops
  static constexpr double kDarkMean = 0.01;     // metered mean (scene-linear) below which the AE is at its limit
};

struct IspRecord {
  bool applied = false;
  double exposure = 1;                                    // e
  double metered_background = 0, metered_with_flare = 0;  // mean Y(clip(bg)), mean Y(clip(bg + flare))
};

struct GhostRecord {
  size_t source = 0;
  cv::Point2d at;
  double k = 0;
  bool centrosymmetric = false;
  std::string template_id;
};

struct SourceRecord {
  cv::Point2d at;
  double radius = 0, intensity = 0;
};

struct ComposedPair {
  // Linear CV_32FC3: the layers before clipping / merging (tests and the preview read them; with ISP the
  // background is the processed one, so a w/oL GT equals it) ...
  cv::Mat background, scattering, reflective, light_source;
  // ... and the outputs: input = clip(bg + flare), gt = bg (+ light source when kept), flare = what the lens added.
  cv::Mat input, gt, flare;
  cv::Mat mask;  // CV_8UC1, 255 on the light sources
  cv::Point crop_origin;
  std::vector<SourceRecord> sources;
  std::vector<GhostRecord> ghosts;
  IspRecord isp;
};

// The camera after the addition, on scene-linear layers: fills `out.input`, `gt`, `flare`, `mask`,
// `isp` and replaces `out.background` (scene-linear on entry) by the processed background.
// `flare` and `light` are the finished (augmented, unclipped) flare and light-source layers.
void apply_isp(ComposedPair& out, const cv::Mat& flare, const cv::Mat& light, bool keep_light_source);

Result<ComposedPair> compose_pair(const ComposeInputs& in);

// The pair's meta record (seed and templates are added by the caller).
nlohmann::json describe_pair(const PairPlan& plan, const ComposedPair& pair);

}  // namespace flarerig::synth
