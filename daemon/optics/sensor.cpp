// Photon shot noise (Gaussian approximation of Poisson), read noise, gain, clipping, quantisation.
#include "daemon/optics/sensor.h"

#include <algorithm>
#include <cmath>

namespace flarerig::optics {

double electrons_per_radiance(const ExposureSettings& s, const SensorModel& sensor) {
  const double aperture = 8.0 / std::max(0.5, s.aperture_f);
  return s.shutter_s * aperture * aperture * sensor.full_well_e;
}

cv::Mat expose(const cv::Mat& irradiance, const ExposureSettings& s, const SensorModel& sensor, std::uint64_t seed) {
  const double e_per = electrons_per_radiance(s, sensor);
  const double gain = std::max(1, s.iso) / 100.0;
  const double levels = std::ldexp(1.0, sensor.bit_depth) - 1.0;
  cv::Mat noise(irradiance.size(), irradiance.type());
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
  cv::Mat out(irradiance.size(), irradiance.type());
  const int n = static_cast<int>(irradiance.total() * irradiance.channels());
  const float* in = irradiance.ptr<float>();
  const float* z = noise.ptr<float>();
  float* dst = out.ptr<float>();
  for (int i = 0; i < n; ++i) {
    double e = std::max(0.0, static_cast<double>(in[i]) * e_per);
    double sigma = std::sqrt(e + sensor.read_noise_e * sensor.read_noise_e);
    double dn = (e + sensor.noise_scale * sigma * z[i]) * gain / sensor.full_well_e + sensor.black_level;
    dn = std::clamp(dn, 0.0, 1.0);
    dst[i] = static_cast<float>(std::round(dn * levels) / levels);
  }
  const int ch = irradiance.channels();
  for (const auto& p : sensor.hot_pixels) {
    if (p.x < 0 || p.y < 0 || p.x >= out.cols || p.y >= out.rows) continue;
    float* px = out.ptr<float>(p.y) + static_cast<size_t>(p.x) * static_cast<size_t>(ch);
    for (int c = 0; c < ch; ++c)
      px[c] = static_cast<float>(std::round(std::min(1.0, px[c] + sensor.hot_pixel_level) * levels) / levels);
  }
  return out;
}

}  // namespace flarerig::optics
