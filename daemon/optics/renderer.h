// Image formation: scene radiance through the lens onto the sensor plane.
// splat: light sources get the PSF at full resolution within `source_radius` (a small FFT per source)
// and its far tail at reduced resolution (one carrying > 10 % of the frame's light: the whole PSF); the dim background gets a separable PSF core at full
// resolution plus the rest of the PSF at reduced resolution (splat_lowrank.h).
// reference: one full-frame FFT convolution of everything with the full PSF, to measure the shortcut.
#pragma once
#include <functional>

#include <opencv2/core.hpp>

#include "daemon/optics/night_scene.h"
#include "daemon/optics/pupil_psf.h"

namespace flarerig::optics {

// Camera pose relative to the GT pose: image = R(rotation) (world - c) + c + (dx, dy).
struct Pose {
  double dx = 0, dy = 0, rotation_deg = 0;
  bool identity() const { return dx == 0 && dy == 0 && rotation_deg == 0; }
};

struct SceneFaults {
  Pose pose;
  double source_flicker = 1.0;  // multiplies the light sources' flux
  bool moving_object = false;   // a car covering `object_area` of the frame
  double object_area = 0.05;
  cv::Point2d object_top_left{-1, -1};  // < 0: lower left of the frame
};

struct RenderOptions {
  int core_radius = 3;      // background PSF core half-width, px (quality knob)
  int tail_factor = 4;      // the rest of the PSF is applied at 1/tail_factor resolution (1: exact)
  int core_rank = 1;        // separable rank of the core filter
  int source_radius = 128;  // light sources get the full-resolution PSF within this radius, px
};

// Linear zero-padded convolution (same size as `image`), kernel centred at (cols/2, rows/2), via DFT.
cv::Mat fft_convolve(const cv::Mat& image, const cv::Mat& kernel);

cv::Mat render_splat(const SimWorld& world, const PsfSet& psf, const SceneFaults& faults,
                     const RenderOptions& options = {});
// A field-dependent lens: each light source gets the PSF of its image position (field_psf.h), its flux
// scaled by that PSF's throughput (cos^4, the cat's eye); the dim background gets `background_psf` and
// the cos^4 falloff.
using SourcePsf = std::function<const PsfSet&(cv::Point2d image_px)>;
cv::Mat render_splat(const SimWorld& world, const PsfSet& background_psf, const SourcePsf& source_psf,
                     const SceneFaults& faults, const RenderOptions& options = {});
cv::Mat render_reference(const SimWorld& world, const PsfSet& psf, const SceneFaults& faults);

// Exact sub-pixel translation of a sampled image (band-limited interpretation, reflect-padded DFT phase
// ramp): out(x) = image(x - (dx, dy)).
cv::Mat translate_band_limited(const cv::Mat& image, double dx, double dy);

// Where a world point lands in the image for a pose.
cv::Point2d apply_pose(const Pose& pose, cv::Point2d world_point, cv::Point2d centre);

}  // namespace flarerig::optics
