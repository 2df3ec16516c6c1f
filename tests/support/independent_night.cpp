// Night static-check pairs of the independent generator: a GT and a flare shot of one analytic night city,
// the flare shot's scene moved rigidly (rendered at the moved coordinates, no resampling), oil/dust flare
// added, both through the sensor with independent noise.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "tests/support/independent_detail.h"
#include "tests/support/independent_frames.h"

namespace flarerig::independent {
namespace {
using detail::Box;

cv::Mat clip_to_float(const cv::Mat& m64) {
  cv::Mat f;
  m64.convertTo(f, CV_32F);
  cv::min(f, 1.0, f);
  cv::max(f, 0.0, f);
  return f;
}

// A car (~5 % of the frame) parked on the road, in scene coordinates; returns its extent.
cv::Rect2d add_car(detail::Scene& sc, uint64_t seed, double light) {
  auto g = detail::stream(seed, 505);
  std::uniform_real_distribution<double> u(0, 1);
  const double W = sc.width, H = sc.height, w = 0.28 * W, h = 0.18 * H;
  const double cx = W * (0.25 + 0.5 * u(g)), cy = std::min(sc.horizon_y + 0.15 * H, H - h / 2 - 2);
  auto e = [&](double r, double gg, double b) {
    return detail::Rgb{r * light / 12000, gg * light / 12000, b * light / 12000};
  };
  Box body{cx, cy + 0.1 * h, w / 2, 0.4 * h, 0, e(14, 12, 12)};
  body.texture = 0, body.gv = -0.3;
  sc.boxes.push_back(body);
  sc.boxes.push_back({cx, cy - 0.3 * h, 0.33 * w, 0.2 * h, 0, e(10, 10, 12)});           // cabin
  sc.boxes.push_back({cx - 0.12 * w, cy - 0.3 * h, 0.13 * w, 0.15 * h, 0, e(4, 4, 6)});  // rear windows
  sc.boxes.push_back({cx + 0.14 * w, cy - 0.3 * h, 0.13 * w, 0.15 * h, 0, e(4, 4, 6)});
  for (double side : {-1.0, 1.0}) {
    sc.boxes.push_back({cx + side * 0.42 * w,
                        cy + 0.05 * h,
                        0.05 * w,
                        0.06 * h,
                        0,
                        {0.45 * light, 0.04 * light, 0.02 * light}});                             // tail lights
    sc.boxes.push_back({cx + side * 0.3 * w, cy + 0.45 * h, 0.09 * w, 0.06 * h, 0, e(2, 2, 2)});  // wheels
  }
  sc.boxes.push_back({cx, cy + 0.2 * h, 0.08 * w, 0.04 * h, 0, e(60, 60, 55)});  // plate
  return {cx - w / 2, cy - h / 2, w, h};
}
}  // namespace

NightPair make_night_pair(const NightPairSpec& spec) {
  NightPair p;
  p.sensor.read_noise_e *= spec.read_noise_scale;
  p.sensor.row_noise_e *= spec.read_noise_scale;
  const int W = spec.width, H = spec.height;
  const detail::Scene scene = detail::make_city(W, H, spec.seed, spec.light_scale, spec.sources);
  detail::Motion m0{0, 0, 0, (W - 1) / 2.0, (H - 1) / 2.0};
  detail::Motion m1{spec.shift_x, spec.shift_y, spec.rotation_deg * CV_PI / 180, m0.cx, m0.cy};

  // d(gt)/dx, d(gt)/dy: exact, from the analytic model (render's derivative pass); 0 where gt clipped.
  cv::Mat dx, dy, unclipped;
  const cv::Mat gt_rad = detail::render(scene, m0, true, &dx, &dy);
  cv::inRange(gt_rad, cv::Scalar::all(-1e300), cv::Scalar::all(0.99999), unclipped);
  dx.setTo(cv::Scalar::all(0), ~unclipped);
  dy.setTo(cv::Scalar::all(0), ~unclipped);
  dx.convertTo(p.gt_dx, CV_32F);
  dy.convertTo(p.gt_dy, CV_32F);

  detail::Scene flare_scene = scene;
  if (spec.moving_object) {
    cv::Rect2d car = add_car(flare_scene, spec.seed, spec.light_scale);
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (cv::Point2d q :
         {car.tl(), car.br(), cv::Point2d(car.x, car.y + car.height), cv::Point2d(car.x + car.width, car.y)}) {
      cv::Point2d f = m1.forward(q);
      x0 = std::min(x0, f.x), y0 = std::min(y0, f.y), x1 = std::max(x1, f.x), y1 = std::max(y1, f.y);
    }
    p.moving_object = cv::Rect(cv::Point(int(std::floor(x0)) - 2, int(std::floor(y0)) - 2),
                               cv::Point(int(std::ceil(x1)) + 3, int(std::ceil(y1)) + 3)) &
                      cv::Rect(0, 0, W, H);
  }
  const cv::Mat flare_base = detail::render(flare_scene, m1, false);
  const std::vector<detail::Blob> lights = detail::moved_sources(flare_scene, m1);
  cv::Mat flare_rad = flare_base.clone();
  detail::add_blobs(flare_rad, lights, 1.0);

  cv::Mat layer = cv::Mat::zeros(H, W, CV_64FC3);
  const detail::FlareLens lens = detail::make_lens(spec.seed);
  detail::add_source_flare(layer, lights, lens, spec.flare_strength);
  detail::add_veil(layer, flare_base, 0.02 * spec.flare_strength);
  if (spec.veiling > 0) {  // a pedestal = veiling x the mean scene level, gently non-uniform (+-25 %)
    const cv::Scalar mean = cv::mean(flare_base);
    auto g = detail::stream(spec.seed, 606);
    std::uniform_real_distribution<double> ph(0, 2 * CV_PI);
    const double a = ph(g), b = ph(g);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const double f = 1 + 0.25 * std::cos(2 * CV_PI * 0.6 * x / W + a) * std::cos(2 * CV_PI * 0.5 * y / H + b);
        auto& px = layer.at<cv::Vec3d>(y, x);
        for (int c = 0; c < 3; ++c) px[c] += spec.veiling * mean[c] * f;
      }
  }
  flare_rad += layer;

  p.gt_clean = clip_to_float(gt_rad);
  p.flare_clean = clip_to_float(flare_rad);
  layer.convertTo(p.flare_layer, CV_32F);
  p.gt = expose(gt_rad, p.sensor, detail::splitmix64(spec.seed) ^ 0x1111, spec.seed);
  p.flare = expose(flare_rad, p.sensor, detail::splitmix64(spec.seed) ^ 0x2222, spec.seed);

  for (const detail::Blob& b : scene.blobs)
    if (b.source) p.sources.emplace_back(b.cx, b.cy);
  for (const auto& b : lights) p.flare_sources.emplace_back(b.cx, b.cy);
  for (std::size_t i : scene.windows) {
    const Box& b = scene.boxes[i];
    p.windows.emplace_back(b.cx - b.hw, b.cy - b.hh, 2 * b.hw, 2 * b.hh);
  }
  p.gain_e_per_dn = p.sensor.full_well_e;
  p.e_per_adu = p.sensor.full_well_e / (std::ldexp(1.0, p.sensor.bits) - 1 - p.sensor.black_level_dn);
  p.read_noise = p.sensor.read_noise_e / p.sensor.full_well_e;
  p.true_shift = {spec.shift_x, spec.shift_y};
  p.true_rotation_deg = spec.rotation_deg;

  cv::Mat clip_g, clip_f;
  cv::inRange(p.gt_clean, cv::Scalar::all(-1), cv::Scalar::all(0.99999), clip_g);
  cv::inRange(p.flare_clean, cv::Scalar::all(-1), cv::Scalar::all(0.99999), clip_f);
  p.source_mask = ~(clip_g & clip_f);
  for (const auto* list : {&p.sources, &p.flare_sources})
    for (cv::Point2d s : *list)
      cv::circle(p.source_mask, cv::Point(int(std::lround(s.x)), int(std::lround(s.y))), 60, 255, -1);
  return p;
}

}  // namespace flarerig::independent
