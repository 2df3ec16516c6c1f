// Renders GT/flare pairs through the same sim camera pipeline the demo and the daemon use (tests, bench).
#include "mocks/sim/sim_pair.h"

#include <opencv2/imgproc.hpp>

#include "daemon/optics/pupil_psf.h"

namespace flarerig::sim {

SimPair render_pair(const SimPairSpec& s) {
  optics::SceneOptions so;
  so.size = s.size;
  so.seed = s.seed;
  so.brightness = s.brightness;
  so.source_flux = s.source_flux;
  so.light_sources = s.light_sources;
  so.repetitive_facade = s.repetitive_facade;
  so.facade_texture = s.facade_texture;
  optics::SimWorld world = optics::make_night_scene(so);
  if (!s.ghosts) world.ghosts.clear();
  if (s.textured_region.area() > 0) {
    // One textured region only: everywhere else the scene keeps its light but loses its structure.
    cv::Mat smooth;
    cv::GaussianBlur(world.background, smooth, cv::Size(), 40, 40, cv::BORDER_REFLECT);
    const cv::Rect keep = s.textured_region & cv::Rect(0, 0, smooth.cols, smooth.rows);
    world.background(keep).copyTo(smooth(keep));
    world.background = smooth;
  }
  ExposureSettings es{400, 0.25, 8.0, 35.0, "daylight"};
  optics::SensorModel sensor;
  sensor.noise_scale = s.noise_scale;
  SimPair out;
  world.lens = *optics::lens_preset(s.gt_lens, s.seed);
  out.gt =
      optics::expose(optics::render_splat(world, optics::make_psf_set(world.lens, {}), {}), es, sensor, s.seed * 3 + 1);
  world.lens = *optics::lens_preset(s.flare_lens, s.seed + 1);
  optics::SceneFaults f;
  f.pose = s.pose;
  f.moving_object = s.moving_object;
  cv::Mat irr = optics::render_splat(world, optics::make_psf_set(world.lens, {}), f);
  if (s.veiling_glare > 0) irr += cv::mean(irr) * s.veiling_glare;
  if (s.exposure_gain != 1.0) irr *= s.exposure_gain;
  out.flare = optics::expose(irr, es, sensor, s.seed * 3 + 2);
  return out;
}

}  // namespace flarerig::sim
