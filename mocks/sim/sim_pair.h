// Sim GT/flare pairs for the analysis tests and the bench: a GT and a flare frame rendered with known camera motion.
#pragma once
#include <string>

#include <opencv2/core.hpp>

#include "daemon/optics/renderer.h"
#include "daemon/optics/sensor.h"

namespace flarerig::sim {

struct SimPairSpec {
  cv::Size size{512, 512};
  std::uint64_t seed = 11;
  std::string gt_lens = "clean";
  std::string flare_lens = "oil";
  optics::Pose pose;        // camera motion of the flare frame
  double brightness = 1.0;  // background radiance factor (low = night frames with SNR < 5)
  double source_flux = 2e4;
  int light_sources = 4;
  bool moving_object = false;
  bool repetitive_facade = true;
  bool facade_texture = true;  // false: no fine texture, only the window grids (the aliasing hard case)
  bool ghosts = true;          // reflective ghosts (they move against the scene when the camera moves)
  double noise_scale = 1.0;    // sensor noise multiplier (0 = noiseless)
  double veiling_glare = 0;    // uniform haze added to the flare frame, as a fraction of the mean level
  double exposure_gain = 1.0;  // flare frame's light relative to the GT (1.03: a 3 % exposure flicker)
  cv::Rect textured_region;    // non-empty: the scene has structure only here (elsewhere a smooth blur of it)
};

struct SimPair {
  cv::Mat gt, flare;  // linear CV_32FC3, sensor output
};

SimPair render_pair(const SimPairSpec& spec);

}  // namespace flarerig::sim
