// Procedural night scenes: sky, building silhouettes with window grids, textured ground, street lamps.
#include "daemon/optics/night_scene.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "drivers/core/image_io.h"

namespace flarerig::optics {
namespace {

cv::Mat noise_field(cv::Size size, double sigma, std::uint64_t seed) {
  cv::Mat n(size, CV_32F);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
  if (sigma > 0) cv::GaussianBlur(n, n, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
  cv::Scalar mean, sd;
  cv::meanStdDev(n, mean, sd);
  return (n - mean[0]) / std::max(sd[0], 1e-9);
}

void fill_rect(cv::Mat& img, cv::Rect r, cv::Vec3f value) {
  r &= cv::Rect(0, 0, img.cols, img.rows);
  if (r.area() > 0) img(r).setTo(cv::Scalar(value[0], value[1], value[2]));
}

}  // namespace

std::vector<GhostSpec> default_ghosts() {
  return {
      {0.55, 14, 3e-4, {0.6, 1.0, 0.5}, 2.0},    // greenish ghost between the centre and the opposite side
      {1.10, 28, 1.5e-4, {1.0, 0.4, 0.9}, 4.0},  // large magenta ghost opposite the source
      {-0.25, 8, 2e-4, {0.9, 0.9, 1.0}, 1.5},    // small ghost on the source's own side
  };
}

SimWorld make_night_scene(const SceneOptions& o) {
  std::mt19937_64 rng(o.seed * 1000003ull + 17);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const int w = o.size.width, h = o.size.height;
  const double scale = w / 1024.0;
  SimWorld world;
  world.seed = o.seed;
  world.ghosts = default_ghosts();
  cv::Mat bg(o.size, CV_32FC3);

  // Sky: faint blue gradient with a little airglow texture.
  cv::Mat sky_tex = noise_field(o.size, 12 * scale, o.seed + 1);
  for (int y = 0; y < h; ++y) {
    auto* row = bg.ptr<cv::Vec3f>(y);
    const float* t = sky_tex.ptr<float>(y);
    float g = 0.012f + 0.01f * static_cast<float>(y) / static_cast<float>(h);
    for (int x = 0; x < w; ++x) {
      float v = g * (1.0f + 0.15f * t[x]);
      row[x] = cv::Vec3f(1.4f * v, 1.0f * v, 0.8f * v);
    }
  }
  // Buildings: silhouettes with facade texture and window grids (repetitive texture).
  cv::Mat facade_tex = noise_field(o.size, 1.5 * scale, o.seed + 2);
  if (!o.facade_texture) facade_tex.setTo(0);
  int x = 0;
  const int horizon = static_cast<int>(h * 0.82);
  while (x < w) {
    int bw = static_cast<int>(uni(90, 220) * scale);
    int top = static_cast<int>(uni(0.18, 0.55) * h);
    cv::Rect b(x, top, bw, horizon - top);
    float base = static_cast<float>(uni(0.03, 0.07));
    cv::Vec3f tint(static_cast<float>(uni(0.8, 1.0)), 1.0f, static_cast<float>(uni(1.0, 1.3)));
    b &= cv::Rect(0, 0, w, h);
    for (int yy = b.y; yy < b.y + b.height; ++yy) {
      auto* row = bg.ptr<cv::Vec3f>(yy);
      const float* t = facade_tex.ptr<float>(yy);
      for (int xx = b.x; xx < b.x + b.width; ++xx) row[xx] = tint * (base * (1.0f + 0.25f * t[xx]));
    }
    if (o.repetitive_facade) {
      int pitch_x = std::max(6, static_cast<int>(uni(14, 22) * scale));
      int pitch_y = std::max(8, static_cast<int>(uni(18, 28) * scale));
      int ww = pitch_x / 2, wh = pitch_y / 2;
      for (int yy = b.y + pitch_y / 2; yy + wh < b.y + b.height - 4; yy += pitch_y)
        for (int xx = b.x + pitch_x / 3; xx + ww < b.x + b.width - 2; xx += pitch_x) {
          double lit = uni(0, 1);
          float v = lit < 0.35 ? static_cast<float>(uni(0.25, 0.9)) : static_cast<float>(uni(0.005, 0.02));
          fill_rect(bg, {xx, yy, ww, wh}, lit < 0.35 ? cv::Vec3f(0.55f * v, 0.85f * v, v) : cv::Vec3f(v, v, v));
        }
    }
    x += bw + static_cast<int>(uni(0, 30) * scale);
  }
  // Ground: textured road with lane markings.
  cv::Mat ground_tex = noise_field(o.size, 2.0 * scale, o.seed + 3);
  if (!o.facade_texture) ground_tex.setTo(0);
  for (int y = horizon; y < h; ++y) {
    auto* row = bg.ptr<cv::Vec3f>(y);
    const float* t = ground_tex.ptr<float>(y);
    for (int xx = 0; xx < w; ++xx) {
      float v = 0.04f * (1.0f + 0.35f * t[xx]);
      row[xx] = cv::Vec3f(v, v, 1.05f * v);
    }
  }
  for (int xx = static_cast<int>(20 * scale); xx < w; xx += static_cast<int>(90 * scale))
    fill_rect(bg,
              {xx, horizon + (h - horizon) / 2, static_cast<int>(40 * scale), std::max(2, static_cast<int>(4 * scale))},
              cv::Vec3f(0.12f, 0.12f, 0.12f));
  bg *= o.brightness;
  // Band-limit so that sub-pixel warps (camera bumps) are accurate.
  cv::GaussianBlur(bg, bg, cv::Size(), 0.7, 0.7, cv::BORDER_REFLECT);
  world.background = bg;

  // Light sources: street lamps and bright windows, varied size, colour and brightness.
  const cv::Vec3d colours[] = {{0.25, 0.65, 1.0}, {1.0, 1.0, 1.0}, {0.9, 0.95, 1.0}, {0.2, 0.3, 1.0}, {1.0, 0.8, 0.6}};
  for (int i = 0; i < o.light_sources; ++i) {
    LightSource s;
    s.x = uni(0.1, 0.9) * w;
    s.y = uni(0.12, 0.7) * h;
    s.radius = uni(0.8, 3.5) * std::max(1.0, scale);
    const cv::Vec3d& c = colours[static_cast<size_t>(uni(0, 4.999))];
    s.flux = c * (o.source_flux * std::pow(10.0, uni(-0.7, 0.7)));
    world.sources.push_back(s);
  }
  return world;
}

Result<SimWorld> world_from_background(const std::filesystem::path& image, const SceneOptions& o) {
  auto loaded = load_linear_image(image);
  if (!loaded) return std::unexpected(loaded.error());
  cv::Mat bg = loaded->linear;
  if (bg.channels() == 1) cv::cvtColor(bg, bg, cv::COLOR_GRAY2BGR);
  SimWorld world = make_night_scene({bg.size(), o.seed, o.light_sources, o.brightness, o.source_flux, false});
  // Night it: user backgrounds are usually daylight exposures.
  world.background = bg * (0.08 * o.brightness);
  cv::GaussianBlur(world.background, world.background, cv::Size(), 0.7, 0.7, cv::BORDER_REFLECT);
  return world;
}

void draw_moving_object(cv::Mat& background, double area_fraction, cv::Point2d top_left, std::uint64_t seed) {
  const double area = area_fraction * static_cast<double>(background.total());
  const int ow = static_cast<int>(std::sqrt(area * 2.0)), oh = static_cast<int>(area / std::max(1, ow));
  cv::Rect r(static_cast<int>(top_left.x), static_cast<int>(top_left.y), ow, oh);
  r &= cv::Rect(0, 0, background.cols, background.rows);
  cv::Mat tex = noise_field(r.size(), 1.2, seed + 99);
  for (int y = 0; y < r.height; ++y) {
    auto* row = background.ptr<cv::Vec3f>(r.y + y);
    const float* t = tex.ptr<float>(y);
    for (int x = 0; x < r.width; ++x) {
      float stripe = ((x / 9 + y / 13) % 2) ? 0.22f : 0.08f;  // body panels
      float v = stripe * (1.0f + 0.3f * t[x]);
      row[r.x + x] = cv::Vec3f(0.6f * v, 0.5f * v, 1.2f * v);
    }
  }
}

}  // namespace flarerig::optics
