// Synthesis vocabulary: the variants of the paper (§5.1), the per-item random stream, transfer curves.
#pragma once
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig::synth {

// base: one scattering flare; r: + a reflective flare anywhere; rp: + one placed centrosymmetrically;
// mr: several sources, independent flares; mrp: several sources sharing one scattering template, every
// source with centrosymmetric ghosts.
enum class Variant { Base, R, Rp, Mr, Mrp };

Result<Variant> parse_variant(const std::string& name);
std::string to_string(Variant variant);
bool needs_reflective(Variant variant);
bool multi_source(Variant variant);

// Every random draw of item k comes from this stream, seeded only by (seed, k): shards and resumed runs
// produce the same bytes. The arithmetic is ours (not std::*_distribution, whose output is implementation-defined).
class ItemRandom {
 public:
  ItemRandom(std::uint64_t seed, std::uint64_t item);
  std::uint64_t next();
  double uniform(double lo, double hi);
  double log_uniform(double lo, double hi) { return std::exp(uniform(std::log(lo), std::log(hi))); }
  int integer(int lo, int hi_inclusive);
  bool coin() { return (next() >> 63) != 0; }
  double normal();
  std::uint64_t sub_seed() { return next(); }

 private:
  std::uint64_t state_;
};

// How 8/16-bit pixels map to linear light: Flare7K's random gamma (x^gamma, gamma drawn in [1.8, 2.2]) or sRGB.
struct Transfer {
  bool srgb = false;
  double gamma = 2.2;
  bool unprocess = false;  // decoding only: then through the inverse tone curve (ISP-aware composition, compose.h)
};

// The ISP's tone curve, smoothstep 3x^2 - 2x^3 on [0, 1] (Brooks et al., "Unprocessing images"), and its inverse.
double tone_curve(double x);
double inverse_tone_curve(double y);

// Encoded image (8U/16U/32F, 1 or 3 channels) -> linear CV_32FC3 (8U/16U: with `unprocess`, scene-linear).
cv::Mat decode_to_linear(const cv::Mat& encoded, const Transfer& transfer);
// Linear CV_32FC3 -> 8-bit encoded with the transfer curve (values clipped to [0, 1]).
cv::Mat encode_8bit(const cv::Mat& linear, const Transfer& transfer);
// Linear CV_32FC3 -> 16-bit linear.
cv::Mat encode_16bit_linear(const cv::Mat& linear);

}  // namespace flarerig::synth
