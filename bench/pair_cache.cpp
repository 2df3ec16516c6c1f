#include "bench/pair_cache.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

namespace flarerig::bench {

std::filesystem::path& pair_cache_dir() {
  static std::filesystem::path dir;
  return dir;
}

sim::SimPair cached_pair(const sim::SimPairSpec& s) {
  const auto& dir = pair_cache_dir();
  if (dir.empty() || s.moving_object || s.textured_region.area() > 0 || s.veiling_glare != 0 ||
      s.exposure_gain != 1.0 || s.brightness != 1.0 || !s.repetitive_facade || !s.facade_texture)
    return sim::render_pair(s);  // only the static section's kinds of pair are cached
  const auto stem =
      dir / fmt::format("pair-{}x{}-{}-{}-{}-{:.6f}-{:.6f}-{:.6f}-n{}-s{}-f{}-g{}", s.size.width, s.size.height,
                        s.gt_lens, s.flare_lens, s.seed, s.pose.dx, s.pose.dy, s.pose.rotation_deg, s.noise_scale,
                        s.light_sources, s.source_flux, s.ghosts ? 1 : 0);
  const auto gt_path = stem.string() + "-gt.tiff", fl_path = stem.string() + "-flare.tiff";
  sim::SimPair p;
  if (std::filesystem::exists(gt_path) && std::filesystem::exists(fl_path)) {
    p.gt = cv::imread(gt_path, cv::IMREAD_UNCHANGED);
    p.flare = cv::imread(fl_path, cv::IMREAD_UNCHANGED);
    if (!p.gt.empty() && !p.flare.empty()) return p;
  }
  p = sim::render_pair(s);
  std::filesystem::create_directories(dir);
  cv::imwrite(gt_path, p.gt);
  cv::imwrite(fl_path, p.flare);
  return p;
}

}  // namespace flarerig::bench
