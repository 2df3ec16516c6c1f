// The random layout of one pair: light sources, which templates, where they go, every augmentation value.
// Pure data drawn from ItemRandom(seed, item); composition (compose.h) is deterministic given a plan.
#pragma once
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "daemon/synth/synth_types.h"

namespace flarerig::synth {

struct LayoutOptions {
  Variant variant = Variant::Base;
  int size = 512;
  size_t scattering_templates = 0, reflective_templates = 0, backgrounds = 0;
  bool srgb = false;  // sRGB transfer instead of Flare7K's random gamma
  // mrp: sources share one scattering template only within this distance (output px; infinity: all share).
  double share_radius_px = std::numeric_limits<double>::infinity();
};

struct SourcePlan {
  cv::Point2d at;            // light-source position in the output image
  double relative_size = 1;  // lamp size relative to the reference lamp, log-uniform in [0.5, 2]
  double intensity = 1;      // flare brightness (Flare7K's brightness jitter, [0.8, 3])
  size_t scattering = 0;     // template index
  double affine_scale = 1, rotation_deg = 0, shear_deg = 0;
  double scale = 1;    // total template scale: size law x affine scale (layout.cpp)
  size_t cluster = 0;  // mrp: the similarity cluster (sources of one cluster share the template)
};

struct ReflectivePlan {
  size_t source = 0, reflective = 0;
  bool centrosymmetric = false;
  double scale = 1;
  double anchor_k = 0;      // centrosymmetric folder templates: the strip's centroid goes to c + k (c - s)
  cv::Point2d anchor_at;    // random placement: where the strip's centroid goes
  double rotation_deg = 0;  // random placement: strip orientation
};

struct AugmentPlan {
  Transfer transfer;
  bool flip_horizontal = false, flip_vertical = false;
  double crop_x = 0, crop_y = 0;  // fractions of the free range of the background crop
  double background_gain = 1, noise_sigma = 0;
  std::uint64_t noise_seed = 0;
  cv::Vec3d colour_gain{1, 1, 1};  // B, G, R gains on the flare (colour shift)
  double blur_sigma = 0, dc_offset = 0;
};

struct PairPlan {
  size_t item = 0;
  Variant variant = Variant::Base;
  size_t background = 0;
  std::vector<SourcePlan> sources;
  std::vector<ReflectivePlan> reflectives;
  AugmentPlan augment;
  std::vector<std::vector<size_t>> clusters;  // mrp: source indices per cluster (one template each)
};

PairPlan plan_pair(const LayoutOptions& options, std::uint64_t seed, size_t item);

// mrp's clusters: in source order, a source joins the first cluster whose every member lies within
// `radius` of it, else it starts a new one. Sources further apart than `radius` never share a cluster.
std::vector<std::vector<size_t>> similarity_clusters(const std::vector<cv::Point2d>& positions, double radius);

// The laws' constants, also written into docs/synthesis.md.
struct LayoutLaws {
  static constexpr double kPositionMargin = 0.12;  // sources inside [m, 1 - m] of the frame
  static constexpr double kMinSeparation = 0.3;    // multi-source: fraction of the frame between sources
  static constexpr double kSizeExponent = 0.5, kIntensityExponent = 0.25;
  static constexpr double kReferenceSize = 512;  // template pixels are image pixels at this output size
};

nlohmann::json augment_json(const AugmentPlan& augment);

}  // namespace flarerig::synth
