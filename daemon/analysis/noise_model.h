// The sensor's noise as a function of signal, var(I) = read_variance + gain * I (image units, 1.0 = white),
// measured from one frame's own pixels, so the static check can weight every pixel by what it is worth.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig {

struct SensorNoise {
  double read_variance = 0;  // variance at zero signal (read noise squared, plus quantisation)
  double gain = 0;           // variance per unit of signal (shot noise: 1 / electrons at white)
  bool measured = false;     // false: too few usable pixels to fit; the values are a conservative guess
  int bins_used = 0;
  // The measured variance per intensity bin (increasing signal), which variance() follows between its
  // ends: where a frame was clipped at black (a PNG of a dark night: negative noise cut off), the noise
  // near zero is smaller than the line says, and a weight or a noise correction from the line would be wrong.
  std::vector<double> table_signal, table_variance;

  double variance(double signal) const {
    const double s = signal > 0 ? signal : 0.0;
    const size_t n = table_signal.size();
    if (n >= 2 && s <= table_signal.back()) {
      if (s <= table_signal.front()) return table_variance.front();
      size_t i = 1;
      while (table_signal[i] < s) ++i;
      const double t = (s - table_signal[i - 1]) / (table_signal[i] - table_signal[i - 1]);
      return table_variance[i - 1] + t * (table_variance[i] - table_variance[i - 1]);
    }
    return read_variance + gain * s;
  }
};

// Fits read_variance + gain * I to the local noise of `image` (linear; CV_32FC1 luminance or CV_32FC3 BGR,
// reduced to luminance): per intensity bin, the MAD of a pixel's difference from the mean of its four
// neighbours (var = 1.25 var(I) on flat areas; edges are a minority of a bin and the MAD ignores them),
// then a weighted least-squares line through the bins. Clipped pixels (>= clip) and their neighbours are
// left out. At most ~`max_samples` pixels are read (rows spread over the frame), so 24 MP costs what 0.15 MP does (28 bins, ~5000 samples each).
SensorNoise estimate_sensor_noise(const cv::Mat& image, double clip = 0.98, int max_samples = 150'000);

}  // namespace flarerig
