// The sensor's noise from darks and flats shot at one set of locked settings: black level, read noise,
// gain (the photon transfer curve: var = mean / g + sigma_read^2, from pair differences, which cancel the
// fixed pattern and any unevenness of the panel), hot pixels, and the same noise model in luminance for
// the static check. Image units throughout (1.0 = white), converted to electrons and DN at the end.
#pragma once
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

struct PtcPoint {
  double shutter_s = 0;
  double mean = 0;      // above black, image units
  double variance = 0;  // temporal, per pixel: var(A - B) / 2
  bool used = false;    // false: clipped or too dark to fit
};

struct SensorCalibrationResult {
  double black_level = 0;      // image units: the median of the darks' mean
  double read_noise = 0;       // sigma at zero signal, image units
  double gain_e_per_unit = 0;  // electrons per image unit (1.0 = white): 1 / the PTC slope
  double e_per_dn = 0;         // electrons per DN of the frames' bit depth
  double read_noise_e = 0;     // read noise in electrons
  double ptc_slope = 0, ptc_intercept = 0;
  // The same model on luminance (Rec. 709), the plane the static check weighs: var = read + gain * I.
  double luminance_read_variance = 0, luminance_gain = 0;
  std::vector<cv::Point> hot_pixels;
  std::vector<PtcPoint> ptc;
  nlohmann::json to_json() const;
};

// The frames, read on demand: a calibration's 20-30 frames never sit in memory together (two at a time;
// the darks are read three times). A frame that cannot be read ends the analysis with its error.
struct SensorFrames {
  int darks = 0;
  std::vector<double> flat_shutter_s;                        // one flat pair per rung of the ladder
  std::function<Result<cv::Mat>(int index)> dark;            // CV_32FC1 or CV_32FC3, linear
  std::function<Result<cv::Mat>(int rung, int which)> flat;  // which: 0 or 1, the pair's two frames
};

struct SensorAnalysisOptions {
  double hot_sigma = 8;             // a hot pixel sits this many read-noise sigmas above black ...
  double hot_fraction = 0.9;        // ... in at least this fraction of the darks
  double clip = 0.95;               // a flat is clipped when more than clipped_fraction of its pixels reach this
  double clipped_fraction = 0.001;  // (one hot pixel or the noise's tail does not clip a whole rung)
  int bit_depth = 16;               // of the frames' DN (e_per_dn)
  double border_fraction = 0.1;     // left out on each side (lens falloff, PSF edges)
};

// Errors: BadInput with what to do (too few frames, identical darks, darks clipped at zero, no usable
// rung), or the error of a frame that could not be read.
Result<SensorCalibrationResult> analyse_sensor_frames(const SensorFrames& frames,
                                                      const SensorAnalysisOptions& options = {});

}  // namespace flarerig
