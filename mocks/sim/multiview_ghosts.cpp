// g = c + k (c - s) for every source and ghost spec, with a visibility test an analysis can be held to.
#include "mocks/sim/multiview_ghosts.h"

#include <cmath>

#include "daemon/optics/slider_scene.h"

namespace flarerig::sim {

std::vector<GhostTruth> ghost_truth(const std::vector<cv::Point2d>& sources,
                                    const std::vector<optics::GhostSpec>& specs, cv::Point2d c, cv::Size size,
                                    const std::vector<cv::Vec3d>& fluxes) {
  std::vector<GhostTruth> out;
  for (size_t i = 0; i < sources.size(); ++i)
    for (size_t j = 0; j < specs.size(); ++j) {
      const optics::GhostSpec& g = specs[j];
      double radiance = 0;
      if (i < fluxes.size()) {
        const cv::Vec3d f = fluxes[i];  // B, G, R: Rec. 709 luminance weights
        radiance = g.fraction * (0.0722 * f[0] * g.tint[0] + 0.7152 * f[1] * g.tint[1] + 0.2126 * f[2] * g.tint[2]) /
                   (CV_PI * g.radius_px * g.radius_px);
      }
      out.push_back({static_cast<int>(i), static_cast<int>(j), g.k, c + g.k * (c - sources[i]),
                     g.radius_px + 2 * g.blur_px, false, radiance});
    }
  for (auto& t : out) {
    const double r = t.radius_px;
    t.visible = t.at.x - r >= 0 && t.at.y - r >= 0 && t.at.x + r <= size.width - 1 && t.at.y + r <= size.height - 1;
    // A source's core and glare (a few tens of px) hides a ghost on top of it.
    for (const auto& s : sources)
      if (cv::norm(t.at - s) < r + 12) t.visible = false;
    for (const auto& o : out)
      if (&o != &t && cv::norm(t.at - o.at) < r + o.radius_px) t.visible = false;
  }
  return out;
}

std::vector<GhostTruth> ghost_truth(const optics::SimWorld& world) {
  std::vector<cv::Point2d> sources;
  std::vector<cv::Vec3d> fluxes;
  for (const auto& s : world.sources)
    sources.push_back(cv::Point2d{s.x, s.y} + parallax_px(world, s.depth_m)), fluxes.push_back(s.flux);
  return ghost_truth(sources, world.ghosts, world.ghost_centre(), world.size(), fluxes);
}

}  // namespace flarerig::sim
