// Splat renderer and its full-FFT reference; both share the scene layers and the ghost layer.
#include "mocks/sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "mocks/sim/slider_scene.h"

namespace flarerig::sim {
namespace {

constexpr double kOlpfSigmaPx = 0.5;

struct PlacedSource {
  cv::Point2d at;
  double radius;
  cv::Vec3d flux;
};

struct SceneLayers {
  cv::Mat background;                 // CV_32FC3, in image coordinates
  std::vector<PlacedSource> sources;  // in image coordinates
};

SceneLayers scene_layers(const SimWorld& world, const SceneFaults& f) {
  SceneLayers out;
  cv::Mat bg = world.layers.empty() ? world.background : composite_layers(world);  // the slider's parallax
  if (f.moving_object) {
    bg = bg.clone();
    cv::Point2d tl = f.object_top_left;
    if (tl.x < 0) tl = {0.06 * bg.cols, 0.78 * bg.rows};
    draw_moving_object(bg, f.object_area, tl, world.seed);
  }
  // The sensor's optical low-pass filter, applied before the pose: the procedural world has hard edges
  // that alias on the pixel grid, and a sub-pixel warp of aliased content is not a shift (it would make
  // the true camera motion itself uncertain by ~0.05 px).
  cv::Mat filtered;  // never in place: `bg` may share the world's pixels
  cv::GaussianBlur(bg, filtered, cv::Size(), kOlpfSigmaPx, kOlpfSigmaPx, cv::BORDER_REFLECT);
  bg = filtered;
  const cv::Point2d c = world.centre();
  out.background = bg;
  if (f.pose.rotation_deg != 0) {
    const cv::Mat m = cv::getRotationMatrix2D(c, -f.pose.rotation_deg, 1.0);  // OpenCV angle is counter-clockwise
    cv::warpAffine(bg, out.background, m, bg.size(), cv::INTER_LANCZOS4, cv::BORDER_REFLECT);
  }
  // Translation exactly (a Lanczos warp of pixel-scale texture is off by up to 0.03 px, more than the
  // static check's own error, so the sim would not know its own truth).
  if (f.pose.dx != 0 || f.pose.dy != 0) out.background = translate_band_limited(out.background, f.pose.dx, f.pose.dy);
  for (const auto& s : world.sources)
    out.sources.push_back({apply_pose(f.pose, cv::Point2d{s.x, s.y} + parallax_px(world, s.depth_m), c), s.radius, s.flux * f.source_flicker});
  return out;
}

// Anti-aliased emitting disc with unit total, as a small patch; `origin` is the patch's top-left pixel.
cv::Mat source_footprint(const PlacedSource& s, cv::Point& origin) {
  const int r = static_cast<int>(std::ceil(s.radius)) + 2;
  origin = {static_cast<int>(std::floor(s.at.x)) - r, static_cast<int>(std::floor(s.at.y)) - r};
  cv::Mat patch(2 * r + 1, 2 * r + 1, CV_32F, cv::Scalar(0));
  constexpr int kSub = 4;  // 4x4 supersampling of each pixel
  for (int y = 0; y < patch.rows; ++y)
    for (int x = 0; x < patch.cols; ++x) {
      int inside = 0;
      for (int sy = 0; sy < kSub; ++sy)
        for (int sx = 0; sx < kSub; ++sx) {
          double px = origin.x + x + (sx + 0.5) / kSub - 0.5 - s.at.x;
          double py = origin.y + y + (sy + 0.5) / kSub - 0.5 - s.at.y;
          inside += (px * px + py * py <= s.radius * s.radius) ? 1 : 0;
        }
      patch.at<float>(y, x) = static_cast<float>(inside);
    }
  double total = cv::sum(patch)[0];
  if (total <= 0) {  // sub-pixel source: put it on the nearest pixel
    patch.at<float>(r + static_cast<int>(std::lround(s.at.y - std::floor(s.at.y))),
                    r + static_cast<int>(std::lround(s.at.x - std::floor(s.at.x)))) = 1.0f;
    total = 1.0;
  }
  return patch / total;
}

// Adds `patch` (whose top-left is at `origin`) into `dst` band `b`, clipped to the frame.
void add_patch(cv::Mat& dst, int band, const cv::Mat& patch, cv::Point origin, double scale) {
  cv::Rect target(origin, patch.size());
  cv::Rect clipped = target & cv::Rect(0, 0, dst.cols, dst.rows);
  for (int y = clipped.y; y < clipped.y + clipped.height; ++y) {
    auto* out = dst.ptr<cv::Vec3f>(y);
    const float* in = patch.ptr<float>(y - origin.y);
    for (int x = clipped.x; x < clipped.x + clipped.width; ++x)
      out[x][band] += static_cast<float>(scale * in[x - origin.x]);
  }
}

// Reflective ghosts: blurred tinted discs on the line through each source and the optical centre.
void add_ghosts(cv::Mat& img, const SimWorld& world, const std::vector<PlacedSource>& sources) {
  const cv::Point2d c = world.ghost_centre();
  for (const auto& s : sources)
    for (const auto& g : world.ghosts) {
      cv::Point2d at = c - g.k * (s.at - c);
      const int r = static_cast<int>(std::ceil(g.radius_px + 3 * g.blur_px)) + 1;
      cv::Point origin(static_cast<int>(at.x) - r, static_cast<int>(at.y) - r);
      if (!(cv::Rect(origin, cv::Size(2 * r + 1, 2 * r + 1)) & cv::Rect(0, 0, img.cols, img.rows)).area()) continue;
      cv::Mat disc(2 * r + 1, 2 * r + 1, CV_32F);
      for (int y = 0; y < disc.rows; ++y)
        for (int x = 0; x < disc.cols; ++x) {
          double d = std::hypot(origin.x + x - at.x, origin.y + y - at.y);
          disc.at<float>(y, x) = static_cast<float>(std::clamp(g.radius_px + 0.5 - d, 0.0, 1.0));
        }
      cv::GaussianBlur(disc, disc, cv::Size(), g.blur_px, g.blur_px, cv::BORDER_CONSTANT);
      double total = cv::sum(disc)[0];
      if (total <= 0) continue;
      for (int b = 0; b < 3; ++b) add_patch(img, b, disc, origin, s.flux[b] * g.fraction * g.tint[b] / total);
    }
}

// Linear convolution of a small patch with the kernel, full output size (patch + kernel - 1).
cv::Mat fft_convolve_full(const cv::Mat& patch, const cv::Mat& kernel) {
  const cv::Size full(patch.cols + kernel.cols - 1, patch.rows + kernel.rows - 1);
  const cv::Size dft(cv::getOptimalDFTSize(full.width), cv::getOptimalDFTSize(full.height));
  cv::Mat a(dft, CV_32F, cv::Scalar(0)), k(dft, CV_32F, cv::Scalar(0));
  patch.copyTo(a(cv::Rect(0, 0, patch.cols, patch.rows)));
  kernel.copyTo(k(cv::Rect(0, 0, kernel.cols, kernel.rows)));
  cv::dft(a, a, 0, patch.rows);
  cv::dft(k, k, 0, kernel.rows);
  cv::mulSpectrums(a, k, a, 0);
  cv::dft(a, a, cv::DFT_INVERSE | cv::DFT_SCALE, full.height);
  return a(cv::Rect(0, 0, full.width, full.height)).clone();
}

// Background through the PSF core (separable, full resolution) plus the tail (reduced resolution).
cv::Mat background_through_lens(const cv::Mat& bg_band, const cv::Mat& psf, const RenderOptions& o) {
  const int n = psf.rows, c = n / 2, rc = std::min(o.core_radius, c - 1);
  cv::Rect core_rect(c - rc, c - rc, 2 * rc + 1, 2 * rc + 1);
  cv::Mat core = psf(core_rect).clone();
  cv::Mat tail = psf.clone();
  tail(core_rect).setTo(0);

  // Core: rank-limited separable filtering (sepFilter2D correlates, so kernels are flipped).
  cv::Mat w, u, vt;
  cv::SVD::compute(core, w, u, vt);
  cv::Mat out(bg_band.size(), CV_32F, cv::Scalar(0)), part;
  for (int i = 0; i < std::min(o.core_rank, core.rows); ++i) {
    float s = std::sqrt(w.at<float>(i));
    cv::Mat ky = u.col(i) * s, kx = vt.row(i).t() * s;
    cv::flip(ky, ky, 0);
    cv::flip(kx, kx, 0);
    cv::sepFilter2D(bg_band, part, CV_32F, kx, ky, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
    out += part;
  }
  // Tail: the background is dim and the tail smooth, so 1/f resolution is enough.
  const int f = std::max(1, o.tail_factor);
  if (f == 1) return out + fft_convolve(bg_band, tail);
  // Block M of the reduced tail sums the displacements [f*M - h, f*M - h + f - 1] (h = f/2), so the
  // PSF centre sits in the middle of block 0 (to within half a pixel when f is even).
  const int h = f / 2, blocks = c / f + 1;
  const int side = (2 * blocks + 1) * f;
  cv::Mat padded(side, side, CV_32F, cv::Scalar(0));
  const int offset = blocks * f + h - c;
  tail.copyTo(padded(cv::Rect(offset, offset, n, n) & cv::Rect(0, 0, side, side)));
  cv::Mat tail_small;
  cv::resize(padded, tail_small, cv::Size(side / f, side / f), 0, 0, cv::INTER_AREA);
  tail_small *= static_cast<float>(f * f);  // block sums, not averages
  // Background: pad to a multiple of f with zeros, block-average, convolve, interpolate back.
  const cv::Size padded_size((bg_band.cols + f - 1) / f * f, (bg_band.rows + f - 1) / f * f);
  cv::Mat bg_padded(padded_size, CV_32F, cv::Scalar(0));
  bg_band.copyTo(bg_padded(cv::Rect(0, 0, bg_band.cols, bg_band.rows)));
  cv::Mat bg_small, lit_small, lit;
  cv::resize(bg_padded, bg_small, cv::Size(padded_size.width / f, padded_size.height / f), 0, 0, cv::INTER_AREA);
  lit_small = fft_convolve(bg_small, tail_small);
  cv::resize(lit_small, lit, padded_size, 0, 0, cv::INTER_LINEAR);
  out += lit(cv::Rect(0, 0, bg_band.cols, bg_band.rows));
  return out;
}

}  // namespace

cv::Mat translate_band_limited(const cv::Mat& image, double dx, double dy) {
  // Reflect-pad so the periodic DFT does not wrap one border onto the other, shift, crop.
  const int pad = 32 + static_cast<int>(std::ceil(std::max(std::abs(dx), std::abs(dy))));
  cv::Mat padded;
  cv::copyMakeBorder(image, padded, pad, pad, pad, pad, cv::BORDER_REFLECT);
  const int m = cv::getOptimalDFTSize(padded.rows), n = cv::getOptimalDFTSize(padded.cols);
  cv::copyMakeBorder(padded, padded, 0, m - padded.rows, 0, n - padded.cols, cv::BORDER_REFLECT);
  std::vector<cv::Vec2f> ramp_x(static_cast<size_t>(n)), ramp_y(static_cast<size_t>(m));
  for (int u = 0; u < n; ++u) {
    const double k = u <= n / 2 ? u : u - n;
    const double a = -2 * std::numbers::pi * k * dx / n;
    ramp_x[static_cast<size_t>(u)] = {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))};
  }
  for (int v = 0; v < m; ++v) {
    const double k = v <= m / 2 ? v : v - m;
    const double a = -2 * std::numbers::pi * k * dy / m;
    ramp_y[static_cast<size_t>(v)] = {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))};
  }
  std::vector<cv::Mat> channels;
  cv::split(padded, channels);
  for (auto& ch : channels) {
    cv::Mat spec;
    cv::dft(ch, spec, cv::DFT_COMPLEX_OUTPUT);
    for (int v = 0; v < m; ++v) {
      auto* row = spec.ptr<cv::Vec2f>(v);
      const cv::Vec2f ry = ramp_y[static_cast<size_t>(v)];
      for (int u = 0; u < n; ++u) {
        const cv::Vec2f r = ramp_x[static_cast<size_t>(u)];
        const float pr = r[0] * ry[0] - r[1] * ry[1], pi = r[0] * ry[1] + r[1] * ry[0];
        const cv::Vec2f z = row[u];
        row[u] = {z[0] * pr - z[1] * pi, z[0] * pi + z[1] * pr};
      }
    }
    cv::dft(spec, ch, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  }
  cv::Mat out;
  cv::merge(channels, out);
  return out(cv::Rect(pad, pad, image.cols, image.rows)).clone();
}

cv::Point2d apply_pose(const Pose& pose, cv::Point2d p, cv::Point2d centre) {
  const double a = pose.rotation_deg * std::numbers::pi / 180.0;
  const double ca = std::cos(a), sa = std::sin(a);
  cv::Point2d d = p - centre;
  return {centre.x + ca * d.x - sa * d.y + pose.dx, centre.y + sa * d.x + ca * d.y + pose.dy};
}

cv::Mat fft_convolve(const cv::Mat& image, const cv::Mat& kernel) {
  cv::Mat full = fft_convolve_full(image, kernel);
  return full(cv::Rect(kernel.cols / 2, kernel.rows / 2, image.cols, image.rows)).clone();
}

namespace {

cv::Mat render_splat_impl(const SimWorld& world, const PsfSet& psf, const SourcePsf* source_psf, const SceneFaults& faults, const RenderOptions& o) {
  SceneLayers layers = scene_layers(world, faults);
  if (source_psf) {
    // Natural vignetting of the background: cos^4 of each pixel's field angle (the sim's 35 mm lens on
    // a 36 mm wide sensor, as field_psf.h).
    const cv::Size size = layers.background.size();
    const double k = 36.0 / size.width / 35.0, cx = (size.width - 1) / 2.0, cy = (size.height - 1) / 2.0;
    for (int y = 0; y < size.height; ++y) {
      auto* row = layers.background.ptr<cv::Vec3f>(y);
      for (int x = 0; x < size.width; ++x) {
        const double t2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) * k * k, c2 = 1 / (1 + t2);
        row[x] *= static_cast<float>(c2 * c2);
      }
    }
  }
  std::vector<cv::Mat> bg_bands;
  cv::split(layers.background, bg_bands);
  std::vector<cv::Mat> lit(3);
  for (int b = 0; b < 3; ++b) lit[b] = background_through_lens(bg_bands[b], psf.band[b], o);
  cv::Mat img;
  cv::merge(lit, img);
  for (const auto& s : layers.sources) {
    const PsfSet& here = source_psf ? (*source_psf)(s.at) : psf;
    const int half = here.size() / 2;
    cv::Point origin;
    cv::Mat fp = source_footprint(s, origin);
    for (int b = 0; b < 3; ++b)
      add_patch(img, b, fft_convolve_full(fp, here.band[b]), origin - cv::Point(half, half), s.flux[b] * here.throughput);
  }
  add_ghosts(img, world, layers.sources);
  return img;
}

}  // namespace

cv::Mat render_splat(const SimWorld& world, const PsfSet& psf, const SceneFaults& faults, const RenderOptions& o) {
  return render_splat_impl(world, psf, nullptr, faults, o);
}

cv::Mat render_splat(const SimWorld& world, const PsfSet& background_psf, const SourcePsf& source_psf, const SceneFaults& faults, const RenderOptions& o) {
  return render_splat_impl(world, background_psf, &source_psf, faults, o);
}

cv::Mat render_reference(const SimWorld& world, const PsfSet& psf, const SceneFaults& faults) {
  SceneLayers layers = scene_layers(world, faults);
  cv::Mat radiance = layers.background.clone();
  for (const auto& s : layers.sources) {
    cv::Point origin;
    cv::Mat fp = source_footprint(s, origin);
    for (int b = 0; b < 3; ++b) add_patch(radiance, b, fp, origin, s.flux[b]);
  }
  std::vector<cv::Mat> bands;
  cv::split(radiance, bands);
  for (int b = 0; b < 3; ++b) bands[b] = fft_convolve(bands[b], psf.band[b]);
  cv::Mat img;
  cv::merge(bands, img);
  add_ghosts(img, world, layers.sources);
  return img;
}

}  // namespace flarerig::sim
