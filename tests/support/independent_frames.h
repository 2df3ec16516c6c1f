// An independent test-frame generator: night static-check pairs and ghost frames, written from physics
// (docs: tests/support/README.md) WITHOUT reading mocks/sim, daemon/synth or the project's renderers, so the
// estimators tuned on the project's own sim can be tested on frames they did not make (DESIGN.md, "Hard cases").
//
// Conventions (every function here):
//  * images are CV_32FC3 in RGB channel order (not OpenCV's BGR), linear light;
//    1.0 = the sensor's white level = full well (12000 e- by default); noisy frames may dip slightly below 0
//    (black-level-subtracted read noise) and are exactly 1.0 where the sensor clipped;
//  * pixel (x, y) has its centre at the continuous coordinate (x, y) (OpenCV's convention); the frame centre is
//    ((w-1)/2, (h-1)/2);
//  * motion: a scene point q of the GT frame appears in the flare frame at T(q) = R(rot)(q - c) + c + shift;
//  * all randomness comes from the seed (splitmix64 streams): same spec, same frames, bit for bit.
#pragma once
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig::independent {

// The sensor: Poisson shot noise in electrons, full-well clipping, Gaussian read noise + a row-correlated read
// noise component, fixed-pattern PRNU, a black level and an N-bit ADC; the output is (DN - black) / (white - black).
struct SensorModel {
  double full_well_e = 12000.0;  // electrons at 1.0
  double read_noise_e = 3.0;     // per-pixel Gaussian read noise, electrons RMS
  double row_noise_e = 0.4;      // a per-row (per-channel) offset, electrons RMS (correlated; NOT in the CRB)
  double prnu = 0.004;           // pixel gain non-uniformity, RMS fraction (fixed pattern, same for every frame)
  int bits = 14;
  double black_level_dn = 512.0;
};

// radiance: CV_32FC3 or CV_64FC3, linear, 1.0 = full well. Returns the noisy CV_32FC3 frame (clipped, quantised).
// noise_seed drives shot/read/row noise; prnu_seed the fixed pattern (pass the same one for both frames of a pair).
cv::Mat expose(const cv::Mat& radiance, const SensorModel& sensor, uint64_t noise_seed, uint64_t prnu_seed);
// Per-pixel, per-channel noise variance (image units^2) of expose() for a noiseless image (without row noise
// and PRNU): read^2 + signal/electrons_per_unit + quantisation step^2/12.
cv::Mat noise_variance(const cv::Mat& clean, const SensorModel& sensor);

// ---------------------------------------------------------------- 1. night static-check pairs
struct NightPairSpec {
  int width = 1024, height = 683;
  uint64_t seed = 1;
  double light_scale = 1.0;  // 1 = a normal night (sky/facades ~20 e-/px, windows 10-90 % of white); 1/16 very dark
  double read_noise_scale = 1.0;    // x SensorModel::read_noise_e (and row noise)
  double shift_x = 0, shift_y = 0;  // px, the flare frame's scene relative to the GT's
  double rotation_deg = 0;          // about the frame centre; positive turns +x towards +y (clockwise as displayed)
  int sources = 3;                  // street lights that clip
  double veiling = 0;  // uniform-ish glare pedestal, in units of the frame's mean scene level: 1 halves contrast
  bool moving_object = false;   // a car (~5 % of the frame) in the flare frame only
  double flare_strength = 1.0;  // x the scattering flare (tail + streaks + corona + whole-frame veil); 0 = none
};

struct NightPair {
  cv::Mat gt, flare;              // noisy, clipped, quantised, CV_32FC3 RGB
  cv::Mat gt_clean, flare_clean;  // noiseless expected values (still clipped at 1.0), without PRNU
  // The net flare light of the flare frame (linear, unclipped): flare_clean = min(moved scene + flare_layer, 1).
  // Slightly negative in the source cores (the oil scatters part of the core's light into the tail).
  cv::Mat flare_layer;
  std::vector<cv::Point2d> sources;        // street-light centres in GT coordinates
  std::vector<cv::Point2d> flare_sources;  // the same lights in the flare frame (T(source))
  std::vector<cv::Rect2d> windows;         // lit windows (GT coordinates, axis-aligned extent)
  // Electrons per 1.0 of image value (= the full well, 12000 by default); NOT per ADC count.
  double gain_e_per_dn = 12000.0;
  double e_per_adu = 0;    // electrons per 14-bit ADC count (full well / (white - black level))
  double read_noise = 0;   // per-pixel read noise in image units (read_noise_e / gain_e_per_dn)
  cv::Point2d true_shift;  // px
  double true_rotation_deg = 0;
  cv::Mat source_mask;     // CV_8U 255: clipped in either clean frame, or within 60 px of a source (both frames)
  cv::Rect moving_object;  // flare-frame pixels of the car, empty without one
  cv::Mat gt_dx, gt_dy;    // CV_32FC3: exact d(gt_clean)/dx, d/dy from the analytic scene, 0 where clipped
  SensorModel sensor;      // the sensor both frames went through
};

NightPair make_night_pair(const NightPairSpec& spec);

// Cramér–Rao bound of the translation, per axis, from the noiseless frames: sigma = 1/sqrt(sum (dY/dx)^2 /
// (var_gt + var_flare)) over pixels outside source_mask (unclipped) and outside the moving object, with
// Y = Rec.709 linear luminance (0.2126 R + 0.7152 G + 0.0722 B) and var = sum_c w_c^2 * noise_variance.
struct Crb {
  double x = 0, y = 0;
};
Crb oracle_crb(const NightPair& pair);
double oracle_crb_px(const NightPair& pair);  // max(x, y)

// ---------------------------------------------------------------- 2. ghost frames
struct GhostFrameSpec {
  int width = 1024, height = 683;
  uint64_t seed = 1;
  cv::Point2d centre{511.5, 341.0};  // optical centre, may be decentred by tens of px
  std::vector<cv::Point2d> sources;
  std::vector<double> ratios{0.35, 0.8, 1.4};  // k; g = c + k (c - s); negative allowed
  double ghost_level = 0.02;                   // ghost peak, fraction of white (before per-family factor <= 1)
  bool textured_scene = true;                  // night city with lit windows 25-90 % of white
  bool with_gt = true;
  double noise_scale = 1;  // x every noise sigma (shot via fewer electrons per white, read); 0 = noiseless
  double scatter = 0.3;    // x the scattering tail around the sources (0 = ghosts only)
};

struct GhostFrame {
  cv::Mat flare, gt;  // gt empty when !with_gt. CV_32FC3 RGB, noisy, clipped
  cv::Mat flare_clean, gt_clean;
  cv::Point2d centre;
  std::vector<cv::Point2d> sources;
  struct Ghost {
    cv::Point2d pos;
    int source;  // index into sources
    int family;  // index into ratios
    double k;
    double radius;  // px, circumradius of the aperture polygon
    double peak;    // fraction of white in the brightest tint channel, at the rim (the centre is 0.8 x peak)
  };
  std::vector<Ghost> ghosts;      // on-frame ghosts only
  std::vector<cv::Rect> windows;  // lit windows, identical in GT and flare
  int blades = 0;                 // the aperture polygon's sides (0 = a disc)
};

GhostFrame make_ghost_frame(const GhostFrameSpec& spec);

// Two sources nearly collinear with the centre: s1 = c + r1 u, s2 = c + r2 R(angle_off_deg) u for a random
// direction u; the rest of the spec is defaulted (override as needed).
GhostFrameSpec collinear_sources_spec(uint64_t seed, double angle_off_deg = 1.0, double r1 = 180, double r2 = 330,
                                      cv::Point2d centre = {511.5, 341.0});

}  // namespace flarerig::independent
