// Hard-case sim pairs: heavy flare, few photons, windows, one textured region, off-centre turn, a car, flicker.
#include "mocks/sim/hard_cases.h"

#include <cmath>
#include <numbers>

namespace flarerig::sim {

const std::vector<HardCase>& all_hard_cases() {
  static const std::vector<HardCase> cases = {
      HardCase::HeavyFlare,        HardCase::FewPhotons,   HardCase::RepetitiveTexture, HardCase::OneTexturedRegion,
      HardCase::OffCentreRotation, HardCase::MovingObject, HardCase::ExposureFlicker};
  return cases;
}

std::string hard_case_name(HardCase c) {
  switch (c) {
    case HardCase::HeavyFlare:
      return "heavy flare over most of the frame";
    case HardCase::FewPhotons:
      return "few photons per pixel (~5 e- background)";
    case HardCase::RepetitiveTexture:
      return "repetitive texture (window grids only)";
    case HardCase::OneTexturedRegion:
      return "one textured region (a quarter of the frame)";
    case HardCase::OffCentreRotation:
      return "rotation 0.005 deg about a point off-centre";
    case HardCase::MovingObject:
      return "moving object (5 % of the frame)";
    case HardCase::ExposureFlicker:
      return "exposure flicker +4 %";
  }
  return "?";
}

HardCasePair hard_case_pair(HardCase c, double dx, double dy, std::uint64_t seed, cv::Size size) {
  HardCasePair out;
  SimPairSpec& s = out.spec;
  s.size = size;
  s.seed = seed;
  s.flare_lens = "oil";
  out.true_dx = dx;
  out.true_dy = dy;
  s.pose = {dx, dy, 0};
  switch (c) {
    case HardCase::HeavyFlare:
      s.flare_lens = "heavy";
      s.light_sources = 8;
      s.source_flux = 6e4;
      s.veiling_glare = 0.5;
      break;
    case HardCase::FewPhotons:
      s.brightness = 0.004;  // facades ~5 e-, sky ~1 e- per pixel at ISO 400
      break;
    case HardCase::RepetitiveTexture:
      // Windows alone: the facade noise texture is smoothed away, only the window grids remain.
      s.facade_texture = false;
      break;
    case HardCase::OneTexturedRegion:
      s.textured_region = cv::Rect(size.width / 2, size.height / 2, size.width / 2, size.height / 2);
      break;
    case HardCase::OffCentreRotation: {
      const double deg = 0.005, a = deg * std::numbers::pi / 180.0;
      const cv::Point2d c0((size.width - 1) / 2.0, (size.height - 1) / 2.0), pivot(0.1 * size.width, 0.1 * size.height);
      // R (p - pivot) + pivot + t = R (p - c) + c + t + (R - I)(c - pivot)
      const cv::Point2d d = c0 - pivot;
      const cv::Point2d extra((std::cos(a) - 1) * d.x - std::sin(a) * d.y, std::sin(a) * d.x + (std::cos(a) - 1) * d.y);
      s.pose = {dx + extra.x, dy + extra.y, deg};
      out.true_dx = s.pose.dx;
      out.true_dy = s.pose.dy;
      out.true_rotation_deg = deg;
      break;
    }
    case HardCase::MovingObject:
      s.moving_object = true;
      break;
    case HardCase::ExposureFlicker:
      s.exposure_gain = 1.04;
      break;
  }
  return out;
}

}  // namespace flarerig::sim
