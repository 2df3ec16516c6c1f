// Variant names, the splitmix64 item stream and the transfer-curve lookup tables.
#include "daemon/synth/synth_types.h"

#include <algorithm>
#include <array>
#include <numbers>
#include <vector>

namespace flarerig::synth {

Result<Variant> parse_variant(const std::string& name) {
  if (name == "base") return Variant::Base;
  if (name == "r") return Variant::R;
  if (name == "rp") return Variant::Rp;
  if (name == "mr") return Variant::Mr;
  if (name == "mrp") return Variant::Mrp;
  return fail(ErrorCode::BadInput, "unknown variant '" + name + "' (known: base, r, rp, mr, mrp)");
}

std::string to_string(Variant v) {
  switch (v) {
    case Variant::Base:
      return "base";
    case Variant::R:
      return "r";
    case Variant::Rp:
      return "rp";
    case Variant::Mr:
      return "mr";
    case Variant::Mrp:
      return "mrp";
  }
  return "?";
}

bool needs_reflective(Variant v) { return v != Variant::Base; }
bool multi_source(Variant v) { return v == Variant::Mr || v == Variant::Mrp; }

namespace {
std::uint64_t splitmix(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
}  // namespace

ItemRandom::ItemRandom(std::uint64_t seed, std::uint64_t item) : state_(seed) {
  std::uint64_t mix = seed ^ (item * 0xD1B54A32D192ED03ull);
  state_ = splitmix(mix) ^ item;
}

std::uint64_t ItemRandom::next() { return splitmix(state_); }

double ItemRandom::uniform(double lo, double hi) {
  const double u = static_cast<double>(next() >> 11) * 0x1.0p-53;
  return lo + (hi - lo) * u;
}

int ItemRandom::integer(int lo, int hi) {
  const auto span = static_cast<std::uint64_t>(hi - lo + 1);
  return lo + static_cast<int>(next() % span);
}

double ItemRandom::normal() {  // Box-Muller
  const double u1 = uniform(1e-300, 1.0), u2 = uniform(0.0, 1.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
}

double tone_curve(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

double inverse_tone_curve(double y) {
  y = std::clamp(y, 0.0, 1.0);
  return 0.5 - std::sin(std::asin(1 - 2 * y) / 3);
}

namespace {

double to_linear(double v, const Transfer& t) {
  const double display = !t.srgb ? std::pow(v, t.gamma) : v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
  return t.unprocess ? inverse_tone_curve(display) : display;
}

double from_linear(double v, const Transfer& t) {
  if (!t.srgb) return std::pow(v, 1.0 / t.gamma);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

}  // namespace

cv::Mat decode_to_linear(const cv::Mat& encoded, const Transfer& t) {
  cv::Mat three = encoded;
  if (encoded.channels() == 1) cv::merge(std::vector<cv::Mat>{encoded, encoded, encoded}, three);
  cv::Mat out;
  if (three.depth() == CV_8U) {
    cv::Mat lut(1, 256, CV_32F);
    for (int i = 0; i < 256; ++i) lut.at<float>(i) = static_cast<float>(to_linear(i / 255.0, t));
    cv::LUT(three, lut, out);
    return out;
  }
  if (three.depth() == CV_16U) {
    std::vector<float> lut(65536);
    for (int i = 0; i < 65536; ++i) lut[static_cast<size_t>(i)] = static_cast<float>(to_linear(i / 65535.0, t));
    out.create(three.size(), CV_32FC3);
    const size_t n = three.total() * 3;
    const cv::Mat keep = three.isContinuous() ? three : three.clone();
    const auto* src = keep.ptr<std::uint16_t>();
    float* dst = out.ptr<float>();
    for (size_t i = 0; i < n; ++i) dst[i] = lut[src[i]];
    return out;
  }
  three.convertTo(out, CV_32FC3);  // float input is taken as linear already
  return out;
}

cv::Mat encode_8bit(const cv::Mat& linear, const Transfer& t) {
  // 16-bit linear quantisation then a 65536-entry table: exact to the 8-bit output everywhere but the
  // deepest shadows, and an order of magnitude cheaper than pow per pixel.
  std::vector<std::uint8_t> lut(65536);
  for (int i = 0; i < 65536; ++i)
    lut[static_cast<size_t>(i)] = static_cast<std::uint8_t>(std::lround(255.0 * from_linear(i / 65535.0, t)));
  cv::Mat u16 = encode_16bit_linear(linear);
  cv::Mat out(u16.size(), CV_8UC(u16.channels()));
  const size_t n = u16.total() * static_cast<size_t>(u16.channels());
  const auto* src = u16.ptr<std::uint16_t>();
  auto* dst = out.ptr<std::uint8_t>();
  for (size_t i = 0; i < n; ++i) dst[i] = lut[src[i]];
  return out;
}

cv::Mat encode_16bit_linear(const cv::Mat& linear) {
  cv::Mat u16;
  linear.convertTo(u16, CV_16UC(linear.channels()), 65535.0);  // saturate_cast clips to [0, 65535]
  return u16;
}

}  // namespace flarerig::synth
