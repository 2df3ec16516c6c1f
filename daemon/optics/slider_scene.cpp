// A skyline far away, facades near by, both translated by their parallax for the slider position.
#include "daemon/optics/slider_scene.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "daemon/optics/renderer.h"

namespace flarerig::optics {
namespace {

cv::Mat unit_noise(cv::Size size, double sigma, std::uint64_t seed) {
  cv::Mat n(size, CV_32F);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
  cv::GaussianBlur(n, n, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
  cv::Scalar mean, sd;
  cv::meanStdDev(n, mean, sd);
  return (n - mean[0]) / std::max(sd[0], 1e-9);
}

// Two facade blocks, one on each side, with texture (what a feature matcher holds on to) and windows.
DepthLayer near_facades(const SceneOptions& o, const SliderSceneOptions& so, double focal_px, std::mt19937_64& rng) {
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const int w = o.size.width, h = o.size.height;
  const double scale = w / 1024.0;
  DepthLayer layer;
  layer.depth_m = so.near_depth_m;
  layer.margin_px = static_cast<int>(std::ceil(focal_px * so.max_slider_mm / 1000.0 / so.near_depth_m)) + 8;
  const cv::Size size(w + 2 * layer.margin_px, h);
  layer.radiance = cv::Mat(size, CV_32FC3, cv::Scalar::all(0));
  layer.alpha = cv::Mat(size, CV_32F, cv::Scalar(0));
  const cv::Mat tex = unit_noise(size, 1.2 * scale, o.seed + 11), coarse = unit_noise(size, 9 * scale, o.seed + 12);
  const int m = layer.margin_px, horizon = static_cast<int>(h * 0.86);
  const cv::Rect blocks[] = {{0, static_cast<int>(h * uni(0.2, 0.35)), m + static_cast<int>(w * 0.27), 0},
                             {m + static_cast<int>(w * 0.73), static_cast<int>(h * uni(0.2, 0.35)),
                              size.width - m - static_cast<int>(w * 0.73), 0}};
  for (cv::Rect b : blocks) {
    b.height = horizon - b.y;
    const float base = static_cast<float>(uni(0.05, 0.08));
    for (int y = b.y; y < b.y + b.height; ++y) {
      auto* rad = layer.radiance.ptr<cv::Vec3f>(y);
      auto* a = layer.alpha.ptr<float>(y);
      const float* t = tex.ptr<float>(y);
      const float* c = coarse.ptr<float>(y);
      for (int x = b.x; x < b.x + b.width; ++x) {
        const float v = base * std::max(0.1f, 1.0f + 0.35f * t[x] + 0.3f * c[x]);
        rad[x] = cv::Vec3f(0.9f * v, v, 1.15f * v);
        a[x] = 1;
      }
    }
    const int pitch_x = std::max(10, static_cast<int>(uni(30, 44) * scale)),
              pitch_y = std::max(12, static_cast<int>(uni(36, 50) * scale));
    for (int y = b.y + pitch_y / 2; y + pitch_y / 2 < b.y + b.height - 6; y += pitch_y)
      for (int x = b.x + pitch_x / 3; x + pitch_x / 2 < b.x + b.width - 4; x += pitch_x) {
        const double lit = uni(0, 1);
        const float v = lit < 0.3 ? static_cast<float>(uni(0.15, 0.6)) : static_cast<float>(uni(0.004, 0.02));
        cv::Rect win(x, y, pitch_x / 2, pitch_y / 2);
        layer.radiance(win).setTo(lit < 0.3 ? cv::Scalar(0.5 * v, 0.8 * v, v) : cv::Scalar(v, v, v));
      }
  }
  // The same band limit as the far layer (night_scene.cpp), on radiance and coverage alike.
  cv::GaussianBlur(layer.radiance, layer.radiance, cv::Size(), 0.7, 0.7, cv::BORDER_REFLECT);
  cv::GaussianBlur(layer.alpha, layer.alpha, cv::Size(), 0.7, 0.7, cv::BORDER_REFLECT);
  return layer;
}

}  // namespace

cv::Point2d parallax_px(const SimWorld& world, double depth_m) {
  if (depth_m <= 0 || world.focal_px <= 0) return {0, 0};
  return {-world.focal_px * world.slider_mm / 1000.0 / depth_m, 0};
}

cv::Mat composite_layers(const SimWorld& world) {
  if (world.layers.empty()) return world.background;
  const cv::Size size = world.size();
  cv::Mat out(size, CV_32FC3, cv::Scalar::all(0));
  for (const auto& layer : world.layers) {
    const double dx = parallax_px(world, layer.depth_m).x;
    cv::Mat rad = layer.radiance, alpha = layer.alpha;
    if (dx != 0) rad = translate_band_limited(rad, dx, 0), alpha = translate_band_limited(alpha, dx, 0);
    const cv::Rect crop(layer.margin_px, 0, size.width, size.height);
    cv::Mat a3;
    cv::merge(std::vector<cv::Mat>(3, cv::max(cv::min(alpha(crop), 1.0), 0.0)), a3);
    out = out.mul(cv::Scalar::all(1) - a3) + rad(crop);
  }
  return out;
}

SimWorld make_slider_scene(const SceneOptions& o, const SliderSceneOptions& so) {
  SimWorld world = make_night_scene(o);
  world.focal_px = o.size.width * 35.0 / 36.0;
  std::mt19937_64 rng(o.seed * 7777ull + 5);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  // The skyline: the whole procedural scene, opaque; its lamps are far too, and only those in the gap
  // between the near facades are kept (the sim draws no occlusion of a source).
  DepthLayer far{world.background, cv::Mat(world.size(), CV_32F, cv::Scalar(1)), so.far_depth_m, 0};
  std::erase_if(world.sources,
                [&](const LightSource& s) { return s.x < 0.36 * o.size.width || s.x > 0.64 * o.size.width; });
  for (auto& s : world.sources) s.depth_m = so.far_depth_m;
  world.layers.push_back(far);
  world.layers.push_back(near_facades(o, so, world.focal_px, rng));
  for (int i = 0; i < so.near_lamps; ++i) {
    LightSource lamp;
    const bool left = i % 2 == 0;
    lamp.x = (left ? uni(0.06, 0.2) : uni(0.8, 0.94)) * o.size.width;
    lamp.y = uni(0.4, 0.7) * o.size.height;
    lamp.radius = 2.0 * std::max(1.0, o.size.width / 1024.0);
    lamp.flux = cv::Vec3d(0.6, 0.8, 1.0) * o.source_flux * uni(0.7, 1.5);
    lamp.depth_m = so.near_depth_m;
    world.sources.push_back(lamp);
  }
  world.background = composite_layers(world);
  return world;
}

}  // namespace flarerig::optics
