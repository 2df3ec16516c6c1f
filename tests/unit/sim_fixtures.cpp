// Renders GT/flare pairs through the same sim camera pipeline the demo and the daemon use.
#include "tests/unit/sim_fixtures.h"

#include "mocks/sim/pupil_psf.h"

namespace flarerig::testing {

SimPair render_pair(const SimPairSpec& s) {
  sim::SceneOptions so;
  so.size = s.size;
  so.seed = s.seed;
  so.brightness = s.brightness;
  so.source_flux = s.source_flux;
  so.light_sources = s.light_sources;
  so.repetitive_facade = s.repetitive_facade;
  sim::SimWorld world = sim::make_night_scene(so);
  ExposureSettings es{400, 0.25, 8.0, 35.0, "daylight"};
  sim::SensorModel sensor;
  SimPair out;
  world.lens = *sim::lens_preset(s.gt_lens, s.seed);
  out.gt = sim::expose(sim::render_splat(world, sim::make_psf_set(world.lens, {}), {}), es, sensor, s.seed * 3 + 1);
  world.lens = *sim::lens_preset(s.flare_lens, s.seed + 1);
  sim::SceneFaults f;
  f.pose = s.pose;
  f.moving_object = s.moving_object;
  cv::Mat irr = sim::render_splat(world, sim::make_psf_set(world.lens, {}), f);
  if (s.veiling_glare > 0) irr += cv::mean(irr) * s.veiling_glare;
  out.flare = sim::expose(irr, es, sensor, s.seed * 3 + 2);
  return out;
}

}  // namespace flarerig::testing
