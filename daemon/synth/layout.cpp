// Draws a pair's layout. The order of draws is part of the output format: changing it changes every item.
#include "daemon/synth/layout.h"

#include <algorithm>
#include <cmath>

namespace flarerig::synth {
namespace {

cv::Point2d draw_position(ItemRandom& rng, int size) {
  const double m = LayoutLaws::kPositionMargin * size;
  return {rng.uniform(m, size - m), rng.uniform(m, size - m)};
}

std::vector<cv::Point2d> draw_positions(ItemRandom& rng, int size, int count) {
  std::vector<cv::Point2d> out;
  for (int i = 0; i < count; ++i) {
    cv::Point2d p = draw_position(rng, size);
    for (int tries = 0; tries < 64; ++tries) {  // keep sources apart (the last try stands if none fits)
      bool apart = true;
      for (const auto& q : out) apart = apart && cv::norm(p - q) >= LayoutLaws::kMinSeparation * size;
      if (apart) break;
      p = draw_position(rng, size);
    }
    out.push_back(p);
  }
  return out;
}

double size_law(const SourcePlan& s, int size) {
  return s.affine_scale * std::pow(s.relative_size, LayoutLaws::kSizeExponent) *
         std::pow(s.intensity, LayoutLaws::kIntensityExponent) * size / LayoutLaws::kReferenceSize;
}

}  // namespace

std::vector<std::vector<size_t>> similarity_clusters(const std::vector<cv::Point2d>& positions, double radius) {
  std::vector<std::vector<size_t>> clusters;
  for (size_t i = 0; i < positions.size(); ++i) {
    auto fits = [&](const std::vector<size_t>& c) {
      return std::all_of(c.begin(), c.end(), [&](size_t j) { return cv::norm(positions[i] - positions[j]) <= radius; });
    };
    auto home = std::find_if(clusters.begin(), clusters.end(), fits);
    if (home == clusters.end())
      clusters.push_back({i});
    else
      home->push_back(i);
  }
  return clusters;
}

PairPlan plan_pair(const LayoutOptions& o, std::uint64_t seed, size_t item) {
  ItemRandom rng(seed, item);
  PairPlan p;
  p.item = item;
  p.variant = o.variant;
  p.background = static_cast<size_t>(rng.next() % std::max<size_t>(o.backgrounds, 1));

  AugmentPlan& a = p.augment;
  a.transfer.srgb = o.srgb;
  a.transfer.gamma = rng.uniform(1.8, 2.2);
  a.flip_horizontal = rng.coin();
  a.flip_vertical = rng.coin();
  a.crop_x = rng.uniform(0, 1);
  a.crop_y = rng.uniform(0, 1);
  a.background_gain = rng.uniform(0.5, 1.2);
  const double z = rng.normal();
  a.noise_sigma = 0.01 * z * z;  // 0.01 x chi-square(1), as Flare7K
  a.noise_seed = rng.sub_seed();
  a.colour_gain = {rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.2)};
  a.blur_sigma = rng.uniform(0.1, 3.0);
  a.dc_offset = rng.uniform(-0.02, 0.02);

  const int count = multi_source(o.variant) ? rng.integer(2, 4) : 1;
  const auto positions = draw_positions(rng, o.size, count);
  // mrp: one lens, so one scattering template, orientation and affine scale for every source.
  const size_t shared_template = static_cast<size_t>(rng.next() % std::max<size_t>(o.scattering_templates, 1));
  const double shared_rotation = rng.uniform(0, 360), shared_shear = rng.uniform(-20, 20),
               shared_scale = rng.uniform(0.8, 1.5);
  const size_t shared_reflective = static_cast<size_t>(rng.next() % std::max<size_t>(o.reflective_templates, 1));
  // mrp with a similarity radius: cluster 0 takes the draws above, every further cluster its own (drawn
  // only when there is more than one cluster, so an unlimited radius keeps the paper's MRP byte for byte).
  struct Shared {
    size_t scattering;
    double rotation, shear, scale;
  };
  std::vector<Shared> per_cluster = {{shared_template, shared_rotation, shared_shear, shared_scale}};
  std::vector<size_t> cluster_of(static_cast<size_t>(count), 0);
  if (o.variant == Variant::Mrp) {
    p.clusters = similarity_clusters(positions, o.share_radius_px);
    for (size_t c = 0; c < p.clusters.size(); ++c) {
      for (size_t i : p.clusters[c]) cluster_of[i] = c;
      if (c == 0) continue;
      const size_t t = static_cast<size_t>(rng.next() % std::max<size_t>(o.scattering_templates, 1));
      const double rotation = rng.uniform(0, 360), shear = rng.uniform(-20, 20), scale = rng.uniform(0.8, 1.5);
      per_cluster.push_back({t, rotation, shear, scale});
    }
  }
  for (int i = 0; i < count; ++i) {
    SourcePlan s;
    s.at = positions[static_cast<size_t>(i)];
    s.relative_size = rng.log_uniform(0.5, 2.0);
    s.intensity = rng.uniform(0.8, 3.0);
    const bool shared = o.variant == Variant::Mrp || i == 0;
    s.cluster = cluster_of[static_cast<size_t>(i)];
    const Shared& mine = per_cluster[s.cluster];
    s.scattering =
        shared ? mine.scattering : static_cast<size_t>(rng.next() % std::max<size_t>(o.scattering_templates, 1));
    s.rotation_deg = shared ? mine.rotation : rng.uniform(0, 360);
    s.shear_deg = shared ? mine.shear : rng.uniform(-20, 20);
    s.affine_scale = shared ? mine.scale : rng.uniform(0.8, 1.5);
    s.scale = size_law(s, o.size);
    p.sources.push_back(s);
  }

  if (needs_reflective(o.variant) && o.reflective_templates > 0) {
    const bool centrosymmetric = o.variant == Variant::Rp || o.variant == Variant::Mrp;
    const int reflectives = multi_source(o.variant) ? count : 1;
    for (int i = 0; i < reflectives; ++i) {
      ReflectivePlan r;
      r.source = static_cast<size_t>(i);
      r.centrosymmetric = centrosymmetric;
      r.reflective = (o.variant == Variant::Mrp || i == 0) ? shared_reflective
                                                           : static_cast<size_t>(rng.next() % o.reflective_templates);
      r.scale = rng.uniform(0.8, 1.2) * std::pow(p.sources[r.source].relative_size, LayoutLaws::kSizeExponent) *
                o.size / LayoutLaws::kReferenceSize;
      r.anchor_k = rng.uniform(0.4, 1.0);
      r.anchor_at = {rng.uniform(0, o.size), rng.uniform(0, o.size)};
      r.rotation_deg = rng.uniform(0, 360);
      p.reflectives.push_back(r);
    }
  }
  return p;
}

nlohmann::json augment_json(const AugmentPlan& a) {
  return {{"transfer", a.transfer.srgb ? nlohmann::json("srgb") : nlohmann::json{{"gamma", a.transfer.gamma}}},
          {"flip_horizontal", a.flip_horizontal},
          {"flip_vertical", a.flip_vertical},
          {"background_gain", a.background_gain},
          {"noise_sigma", a.noise_sigma},
          {"noise_seed", a.noise_seed},
          {"colour_gain_bgr", {a.colour_gain[0], a.colour_gain[1], a.colour_gain[2]}},
          {"blur_sigma", a.blur_sigma},
          {"dc_offset", a.dc_offset},
          {"clip", {0.0, 1.0}}};
}

}  // namespace flarerig::synth
