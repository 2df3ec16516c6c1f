// Sensor model: exposure, ISO gain, shot + read noise, saturation, quantisation.
#pragma once
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/core/frame.h"

namespace flarerig::optics {

struct SensorModel {
  double full_well_e = 30000;  // electrons at saturation, base ISO 100
  double read_noise_e = 3.0;
  int bit_depth = 16;
  double noise_scale = 1.0;  // 0: noiseless (diagnostics: separates noise from model error)
  double black_level = 0;    // DN (0..1) every pixel sits on before clipping, as a real sensor's pedestal
  // Pixels (x, y) whose dark current adds `hot_pixel_level` DN to every channel of every frame.
  std::vector<cv::Point> hot_pixels;
  double hot_pixel_level = 0.02;
};

// Irradiance (radiance units of night_scene.h) -> linear DN in [0, 1], quantised to bit_depth.
cv::Mat expose(const cv::Mat& irradiance, const ExposureSettings& settings, const SensorModel& sensor,
               std::uint64_t seed);

// Electrons per unit radiance for these settings (shutter, aperture).
double electrons_per_radiance(const ExposureSettings& settings, const SensorModel& sensor);

}  // namespace flarerig::optics
