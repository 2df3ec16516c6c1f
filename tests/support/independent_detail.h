// Internals of the independent generator (independent_frames.h): an analytic scene of soft-edged boxes,
// Gaussian blobs and band-limited texture, rendered at any rigid motion without resampling.
#pragma once
#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig::independent::detail {

using Rgb = std::array<double, 3>;

inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
inline std::mt19937_64 stream(uint64_t seed, uint64_t id) { return std::mt19937_64(splitmix64(seed ^ splitmix64(id))); }

// Band-limited texture: a sum of cosines in scene coordinates; factor = 1 + sum a cos(k.q + phase).
struct Wave {
  double kx, ky, phase, amp;
};

// A rectangle (its own orientation) convolved with an isotropic Gaussian (the clean lens core + pixel aperture):
// coverage = [Phi((hw-u)/s) - Phi((-hw-u)/s)] [same in v]; exact at any sub-pixel position and rotation.
struct Box {
  double cx, cy, hw, hh, angle = 0;
  Rgb rgb{};              // linear radiance, 1.0 = full well at light_scale 1
  bool over = true;       // true: occludes what is under it; false: adds
  double gu = 0, gv = 0;  // relative linear brightness gradient across the box (local u, v in half-widths)
  int texture = -1;       // index into Scene::textures or -1
};

// A Gaussian of peak radiance rgb: a point source (it flares) or, with source = false, a smooth glow / star;
// `under` ones (stars, sky glow) are painted before the boxes, so buildings hide them.
struct Blob {
  double cx, cy, sigma;
  Rgb rgb;
  bool source = true;
  bool under = false;
};

struct Scene {
  int width = 0, height = 0;
  double edge_sigma = 0.65;      // px: lens core 0.6 (+) pixel box 0.29
  Rgb sky_top{}, sky_horizon{};  // vertical sky gradient
  double horizon_y = 0;
  std::vector<std::vector<Wave>> textures;
  std::vector<Box> boxes;            // painted in order
  std::vector<Blob> blobs;           // added last
  std::vector<std::size_t> windows;  // indices into boxes of the lit windows
};

struct Motion {
  double tx = 0, ty = 0, rot_rad = 0, cx = 0, cy = 0;
  cv::Point2d forward(cv::Point2d q) const;  // scene (GT) -> frame
  cv::Point2d inverse(cv::Point2d p) const;  // frame -> scene
};

// CV_64FC3 (RGB): the scene seen through a clean lens at motion m; blobs only if with_blobs.
// with_sources: also the blobs that are point sources (glows are always drawn). With dx and dy, also the exact
// spatial derivatives d/dx, d/dy of the (unclipped) image, from the same analytic model.
cv::Mat render(const Scene& scene, const Motion& m, bool with_sources, cv::Mat* dx = nullptr, cv::Mat* dy = nullptr);
// Adds blobs (frame coordinates) times scale to out (CV_64FC3); deriv 1/2: their d/dx, d/dy instead.
void add_blobs(cv::Mat& out, const std::vector<Blob>& blobs, double scale, int deriv = 0);
// The scene's point sources, moved by m.
std::vector<Blob> moved_sources(const Scene& scene, const Motion& m);

// A night city (windows 10-90 % of white times light), `sources` street lights; window_min/max override the range.
Scene make_city(int width, int height, uint64_t seed, double light, int sources, double window_min = 0.10,
                double window_max = 0.90);

// The oil/dust scattering flare of one frame: analytic PSF tail (power law) + streaks + corona ring, chromatic,
// around each blob (flare-frame positions given), energy from the blob; plus a weak whole-frame veil of `base`.
struct FlareLens {
  double beta, r0, f_tail, f_streak, f_ring, ring_r, ring_w;
  std::vector<double> streak_angles, streak_gains;
  Rgb chroma{1.12, 1.0, 0.87};  // radial scale per channel (scattering angle ~ wavelength)
  Rgb tint{1.0, 0.94, 0.80};    // oil transmission tint of the scattered light
};
FlareLens make_lens(uint64_t seed);
// Adds the flare of `blobs` (already in frame coordinates) to out (CV_64FC3) and returns the fraction of each
// blob's light that left its core (the core must be scaled by 1 - that).
double add_source_flare(cv::Mat& out, const std::vector<Blob>& blobs, const FlareLens& lens, double strength);
void add_veil(cv::Mat& out, const cv::Mat& base, double fraction);

}  // namespace flarerig::independent::detail
