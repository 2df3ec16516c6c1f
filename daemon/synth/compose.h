// Composition of one pair in linear light: background + scattering flares + reflective flares, with
// Flare7K's augmentations, given a plan (layout.h) and the templates it names.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "daemon/synth/layout.h"
#include "daemon/synth/templates.h"

namespace flarerig::synth {

struct ComposeInputs {
  const PairPlan* plan = nullptr;
  cv::Mat background;                      // encoded as read (8U/16U), at least size x size
  std::vector<ScatteringPtr> scattering;   // one per plan source
  std::vector<ReflectivePtr> reflective;   // one per plan reflective
  cv::Point2d centre;                      // optical centre in output pixels
  int size = 512;
  bool keep_light_source = true;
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
  // Linear CV_32FC3: the layers before clipping / merging (tests and the preview read them) ...
  cv::Mat background, scattering, reflective, light_source;
  // ... and the outputs: input = clip(bg + flare), gt = bg (+ light source when kept), flare = what the lens added.
  cv::Mat input, gt, flare;
  cv::Mat mask;  // CV_8UC1, 255 on the light sources
  cv::Point crop_origin;
  std::vector<SourceRecord> sources;
  std::vector<GhostRecord> ghosts;
};

Result<ComposedPair> compose_pair(const ComposeInputs& in);

// The pair's meta record (seed and templates are added by the caller).
nlohmann::json describe_pair(const PairPlan& plan, const ComposedPair& pair);

}  // namespace flarerig::synth
