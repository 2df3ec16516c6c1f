// Ghost frames of the independent generator: for a lens's ratios k, every source s has a ghost at
// g = c + k (c - s): a defocused image of the aperture (a soft regular polygon of the lens's blade count, or a
// disc), tinted by the coating that reflected it, brighter towards its rim, radius growing with |k|.
#include <algorithm>
#include <cmath>

#include "tests/support/independent_detail.h"
#include "tests/support/independent_frames.h"

namespace flarerig::independent {
namespace {
double uni(std::mt19937_64& g, double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); }

// Coverage of a soft-edged regular polygon (blades sides, 0 = disc) of circumradius R at offset (dx, dy).
double aperture(double dx, double dy, double R, int blades, double rot, double sigma) {
  double d;
  if (blades == 0) {
    d = std::hypot(dx, dy) - R;
  } else {
    d = -1e300;
    for (int j = 0; j < blades; ++j) {
      const double a = rot + 2 * CV_PI * (j + 0.5) / blades;
      d = std::max(d, dx * std::cos(a) + dy * std::sin(a));
    }
    d -= R * std::cos(CV_PI / blades);
  }
  return 0.5 * std::erfc(d / (sigma * std::sqrt(2.0)));
}
}  // namespace

GhostFrame make_ghost_frame(const GhostFrameSpec& spec) {
  const int W = spec.width, H = spec.height;
  const double sz = W / 1024.0;
  GhostFrame out;
  out.centre = spec.centre;
  out.sources = spec.sources;
  detail::Scene scene;
  if (spec.textured_scene) {
    scene = detail::make_city(W, H, spec.seed, 1.0, 0, 0.25, 0.90);
  } else {
    scene.width = W, scene.height = H, scene.horizon_y = H;
    scene.sky_top = {6 / 12000.0, 6 / 12000.0, 8 / 12000.0};
    scene.sky_horizon = {20 / 12000.0, 17 / 12000.0, 14 / 12000.0};
  }
  for (cv::Point2d s : spec.sources) scene.blobs.push_back({s.x, s.y, 1.3 * sz, {150, 140, 125}, true});
  for (std::size_t i : scene.windows) {
    const detail::Box& b = scene.boxes[i];
    out.windows.push_back(cv::Rect(cv::Point(int(std::lround(b.cx - b.hw)), int(std::lround(b.cy - b.hh))),
                                   cv::Point(int(std::lround(b.cx + b.hw)), int(std::lround(b.cy + b.hh)))));
  }
  const detail::Motion still{0, 0, 0, 0, 0};
  const cv::Mat gt_rad = detail::render(scene, still, true);
  cv::Mat flare_rad = gt_rad.clone();
  if (spec.scatter > 0)
    detail::add_source_flare(flare_rad, detail::moved_sources(scene, still), detail::make_lens(spec.seed),
                             spec.scatter);

  auto g = detail::stream(spec.seed, 707);
  const int blade_choices[5] = {0, 5, 6, 7, 9};
  out.blades = blade_choices[int(uni(g, 0, 5)) % 5];
  const double rot = uni(g, 0, 2 * CV_PI);
  const detail::Rgb palette[5] = {
      {0.45, 1.0, 0.55}, {0.85, 0.40, 1.0}, {1.0, 0.72, 0.28}, {0.40, 0.85, 1.0}, {1.0, 0.5, 0.7}};
  const detail::Rgb chroma_r{1.02, 1.0, 0.98};  // lateral colour of the ghost's size
  const std::size_t first_tint = std::size_t(uni(g, 0, 5));
  for (std::size_t fi = 0; fi < spec.ratios.size(); ++fi) {
    const double k = spec.ratios[fi];
    const detail::Rgb tint = palette[(first_tint + fi) % 5];  // one coating per family
    const double fam = fi == 0 ? 1.0 : uni(g, 0.6, 1.0);
    const double R = (5 + 24 * std::pow(std::abs(k), 1.25)) * sz, sigma = 0.6 + 0.06 * R;
    for (std::size_t si = 0; si < spec.sources.size(); ++si) {
      const cv::Point2d s = spec.sources[si], c = spec.centre;
      const cv::Point2d gp = c + k * (c - s);
      if (gp.x < 0 || gp.y < 0 || gp.x > W - 1 || gp.y > H - 1) continue;
      const double peak = spec.ghost_level * fam;
      out.ghosts.push_back({gp, int(si), int(fi), k, R, peak});
      const double ext = R * 1.03 + 5 * sigma;
      for (int y = std::max(0, int(gp.y - ext)); y <= std::min(H - 1, int(gp.y + ext) + 1); ++y)
        for (int x = std::max(0, int(gp.x - ext)); x <= std::min(W - 1, int(gp.x + ext) + 1); ++x) {
          const double dx = x - gp.x, dy = y - gp.y, rho2 = (dx * dx + dy * dy) / (R * R);
          auto& px = flare_rad.at<cv::Vec3d>(y, x);
          for (int ch = 0; ch < 3; ++ch) {
            const double cov = aperture(dx, dy, R * chroma_r[ch], out.blades, rot, sigma);
            px[ch] += peak * tint[ch] * cov * (0.8 + 0.2 * std::min(rho2, 1.0));
          }
        }
    }
  }

  SensorModel sensor;
  const double ns = spec.noise_scale;
  auto to_float = [](const cv::Mat& m) {
    cv::Mat f;
    m.convertTo(f, CV_32F);
    cv::min(f, 1.0, f);
    cv::max(f, 0.0, f);
    return f;
  };
  out.flare_clean = to_float(flare_rad);
  if (spec.with_gt) out.gt_clean = to_float(gt_rad);
  if (ns <= 0) {
    out.flare = out.flare_clean.clone();
    if (spec.with_gt) out.gt = out.gt_clean.clone();
    return out;
  }
  sensor.full_well_e /= ns * ns;  // every sigma in image units scales by ns
  sensor.read_noise_e /= ns;
  sensor.row_noise_e /= ns;
  out.flare = expose(flare_rad, sensor, detail::splitmix64(spec.seed) ^ 0x3333, spec.seed);
  if (spec.with_gt) out.gt = expose(gt_rad, sensor, detail::splitmix64(spec.seed) ^ 0x4444, spec.seed);
  return out;
}

GhostFrameSpec collinear_sources_spec(uint64_t seed, double angle_off_deg, double r1, double r2, cv::Point2d centre) {
  auto g = detail::stream(seed, 808);
  const double a = uni(g, -25, 25) * CV_PI / 180 + (uni(g, 0, 1) < 0.5 ? CV_PI : 0.0);
  const double b = a + angle_off_deg * CV_PI / 180;
  GhostFrameSpec spec;
  spec.seed = seed;
  spec.centre = centre;
  spec.sources = {centre + r1 * cv::Point2d(std::cos(a), std::sin(a)),
                  centre + r2 * cv::Point2d(std::cos(b), std::sin(b))};
  return spec;
}

}  // namespace flarerig::independent
