// The splat renderer's fast path (#13 part 4): one PSF band split into what needs full resolution and
// what does not.
//
//   background ⊛ PSF ≈ background ⊛ C  +  U( D(background) ⊛ K )
//   source ⊛ PSF     ≈ source ⊛ (W · PSF)  +  U( D(source) ⊛ K_far )
//
// C is a small separable core (rank r, radius r_c: the SVD of the PSF's centre), applied at full
// resolution; K is PSF − C at 1/f resolution (D: f×f block means, U: bilinear interpolation). K is
// designed in the Fourier domain: band-limited to the low-resolution Nyquist (a raised-cosine edge) and
// divided by the response of D then U there, so the low-resolution path passes PSF − C's transfer
// instead of a blurred copy of it. A light source is bright, so it gets the PSF itself within the window
// W (radius `source_radius`, a raised-cosine edge) by a small FFT per source, and only the far tail
// outside it at low resolution (a source carrying a large share of the frame's light gets the whole PSF:
// renderer.cpp). Error and speed against the full-frame FFT: bench/RESULTS.md.
#pragma once
#include <array>
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig::optics {

struct LowRankOptions {
  int core_radius = 3;      // C's half-width, px
  int core_rank = 1;        // C's separable rank
  int factor = 4;           // f: the tail's resolution is 1/f (1: the tail at full resolution, exact)
  int source_radius = 128;  // W's radius: sources get the full-resolution PSF within it
};

// A PSF set (bands B, G, R) prepared for a frame (CV_32F kernels). The core is one for the three bands
// (from the middle band), so the full-resolution passes run on the interleaved colour image; what it
// misses of the other bands' PSFs goes into their tails.
struct LowRankPsf {
  int factor = 1;
  std::vector<cv::Mat> core_x, core_y;  // sepFilter2D taps (already flipped: sepFilter2D correlates)
  std::array<cv::Mat, 3> tail;          // f > 1: K at 1/f (centred); f = 1: PSF − C at full resolution
  std::array<cv::Mat, 3> near;          // W · PSF (centred, odd size): what a source gets at full resolution
  std::array<cv::Mat, 3> far;           // K_far at 1/f (centred); empty when W covers the whole PSF or f = 1
  std::array<cv::Mat, 3> whole;         // the sources' PSF (centred, odd size): for a source too bright for K_far
};

// `background` and `sources` may differ (the background's may include the sensor's low-pass filter).
LowRankPsf prepare_lowrank(const std::array<cv::Mat, 3>& background, const std::array<cv::Mat, 3>& sources,
                           const LowRankOptions& options);

// A light source as 1/f block means of its unit-sum footprint (the part inside the frame), for its far tail.
struct SmallSource {
  cv::Mat patch;     // CV_32F
  cv::Point origin;  // top-left, in blocks
  cv::Vec3d flux;
};

// background ⊛ PSF (CV_32FC3, same size), plus the far tails (K_far) of `sources`.
cv::Mat lowrank_convolve(const cv::Mat& background, const std::vector<SmallSource>& sources, const LowRankPsf& psf);

// Size of the 1/f block-mean image of a frame (padded up to a multiple of f).
cv::Size lowrank_small_size(cv::Size frame, int factor);

}  // namespace flarerig::optics
