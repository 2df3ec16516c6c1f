// Splat renderer and its full-FFT reference; both share the scene layers and the ghost layer.
#include "daemon/optics/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "daemon/optics/slider_scene.h"
#include "daemon/optics/splat_lowrank.h"

namespace flarerig::optics {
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

// `olpf` false: the caller folds the optical low-pass filter into the PSF instead (only without a pose:
// the filter must come before a warp).
SceneLayers scene_layers(const SimWorld& world, const SceneFaults& f, bool olpf = true) {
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
  if (olpf) {
    cv::Mat filtered;  // never in place: `bg` may share the world's pixels
    cv::GaussianBlur(bg, filtered, cv::Size(), kOlpfSigmaPx, kOlpfSigmaPx, cv::BORDER_REFLECT);
    bg = filtered;
  }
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
    out.sources.push_back({apply_pose(f.pose, cv::Point2d{s.x, s.y} + parallax_px(world, s.depth_m), c), s.radius,
                           s.flux * f.source_flicker});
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

// One footprint's spectrum at the size shared by all sources of a frame (CCS, CV_32F).
cv::Mat padded_spectrum(const cv::Mat& patch, cv::Size dft) {
  cv::Mat s(dft, CV_32F, cv::Scalar(0));
  patch.copyTo(s(cv::Rect(0, 0, patch.cols, patch.rows)));
  cv::dft(s, s, 0, patch.rows);
  return s;
}

struct Footprint {
  cv::Mat patch;  // unit sum
  cv::Point origin;
};

// A footprint's part inside the frame as 1/f block means (the input of its far tail).
SmallSource block_means(const Footprint& fp, const cv::Vec3d& flux, cv::Size frame, int f) {
  SmallSource out;
  out.flux = flux;
  const cv::Rect in_frame = cv::Rect(fp.origin, fp.patch.size()) & cv::Rect(0, 0, frame.width, frame.height);
  if (in_frame.area() == 0) return out;
  out.origin = {in_frame.x / f, in_frame.y / f};
  const cv::Point end((in_frame.br().x - 1) / f, (in_frame.br().y - 1) / f);
  out.patch = cv::Mat(end.y - out.origin.y + 1, end.x - out.origin.x + 1, CV_32F, cv::Scalar(0));
  for (int y = in_frame.y; y < in_frame.br().y; ++y)
    for (int x = in_frame.x; x < in_frame.br().x; ++x)
      out.patch.at<float>(y / f - out.origin.y, x / f - out.origin.x) +=
          fp.patch.at<float>(y - fp.origin.y, x - fp.origin.x) / static_cast<float>(f * f);
  return out;
}

// Each source in `which` through `kernels` (centred, odd, one size) by one small FFT each, added to `img`.
void splat_sources(cv::Mat& img, const std::vector<Footprint>& fps, const std::vector<PlacedSource>& sources,
                   const std::vector<size_t>& which, const std::array<cv::Mat, 3>& kernels) {
  if (which.empty()) return;
  int largest = 0;
  for (const size_t i : which) largest = std::max(largest, fps[i].patch.rows);
  const int k = kernels[0].rows, side = cv::getOptimalDFTSize(largest + k - 1);
  const cv::Size dft(side, side);
  std::array<cv::Mat, 3> kernel_spectra;
  for (int b = 0; b < 3; ++b) kernel_spectra[b] = padded_spectrum(kernels[b], dft);
  std::vector<std::array<cv::Mat, 3>> lit(which.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(which.size())), [&](const cv::Range& r) {
    for (int j = r.start; j < r.end; ++j) {
      const Footprint& fp = fps[which[static_cast<size_t>(j)]];
      const cv::Mat spectrum = padded_spectrum(fp.patch, dft);
      const int n = fp.patch.rows + k - 1;
      for (int b = 0; b < 3; ++b) {
        cv::Mat spec;
        cv::mulSpectrums(spectrum, kernel_spectra[b], spec, 0);
        cv::dft(spec, spec, cv::DFT_INVERSE | cv::DFT_SCALE, n);
        lit[static_cast<size_t>(j)][b] = spec(cv::Rect(0, 0, n, n));
      }
    }
  });
  for (size_t j = 0; j < which.size(); ++j)
    for (int b = 0; b < 3; ++b)
      add_patch(img, b, lit[j][b], fps[which[j]].origin - cv::Point(k / 2, k / 2), sources[which[j]].flux[b]);
}

// A source carrying more than this share of the frame's light gets its whole PSF at full resolution: its
// far tail at 1/f would be most of the frame's error (speckle of a small bright source).
constexpr double kBrightShare = 0.1;

cv::Mat render_splat_impl(const SimWorld& world, const PsfSet& psf, const SourcePsf* source_psf,
                          const SceneFaults& faults, const RenderOptions& o) {
  // Without a pose the optical low-pass filter is the same linear operator applied to the PSF (once,
  // 512^2 px) instead of to the frame; with one it must come before the warp (scene_layers).
  const bool olpf_in_psf = faults.pose.identity();
  SceneLayers layers = scene_layers(world, faults, !olpf_in_psf);
  if (source_psf) {
    // Natural vignetting of the background: cos^4 of each pixel's field angle (the sim's 35 mm lens on
    // a 36 mm wide sensor, as field_psf.h). Never in place on the world's own pixels.
    if (layers.background.data == world.background.data) layers.background = layers.background.clone();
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
  const cv::Size size = layers.background.size();
  std::array<cv::Mat, 3> bg_psf;  // fresh matrices: the caller's PSF must not be blurred in place
  for (int b = 0; b < 3; ++b) {
    if (olpf_in_psf)
      cv::GaussianBlur(psf.band[b], bg_psf[b], cv::Size(), kOlpfSigmaPx, kOlpfSigmaPx, cv::BORDER_CONSTANT);
    else
      bg_psf[b] = psf.band[b];
  }
  const LowRankPsf lens =
      prepare_lowrank(bg_psf, psf.band, {o.core_radius, o.core_rank, std::max(1, o.tail_factor), o.source_radius});
  std::vector<Footprint> fps;
  for (const auto& s : layers.sources) {
    Footprint fp;
    fp.patch = source_footprint(s, fp.origin);
    fps.push_back(std::move(fp));
  }
  // With one PSF for the field, the sources' far tails join the background's low-resolution pass,
  // except for the bright ones.
  const bool shared = !source_psf && !fps.empty();
  std::vector<size_t> ordinary, bright;
  if (shared) {
    double light = 0;  // the frame's light: the background (every 8th row) and the sources
    for (int y = 0; y < size.height; y += 8) {
      const cv::Scalar row = cv::sum(layers.background.row(y));
      light += 8 * (row[0] + row[1] + row[2]);
    }
    for (const auto& s : layers.sources) light += s.flux[0] + s.flux[1] + s.flux[2];
    for (size_t i = 0; i < fps.size(); ++i) {
      const cv::Vec3d& flux = layers.sources[i].flux;
      (lens.far[0].empty() || flux[0] + flux[1] + flux[2] <= kBrightShare * light ? ordinary : bright).push_back(i);
    }
  }
  std::vector<SmallSource> far_tails;
  if (!lens.far[0].empty())
    for (const size_t i : ordinary) {
      SmallSource small = block_means(fps[i], layers.sources[i].flux, size, lens.factor);
      if (!small.patch.empty()) far_tails.push_back(std::move(small));
    }
  cv::Mat img = lowrank_convolve(layers.background, far_tails, lens);
  layers.background.release();
  if (shared) {
    splat_sources(img, fps, layers.sources, ordinary, lens.near);  // near the source, the PSF itself (window W)
    splat_sources(img, fps, layers.sources, bright, lens.whole);
  } else {
    // A field-dependent lens: each source gets the whole PSF of its position.
    for (size_t i = 0; i < fps.size(); ++i) {
      const PlacedSource& s = layers.sources[i];
      const PsfSet& here = (*source_psf)(s.at);
      const int half = here.size() / 2;
      for (int b = 0; b < 3; ++b)
        add_patch(img, b, fft_convolve_full(fps[i].patch, here.band[b]), fps[i].origin - cv::Point(half, half),
                  s.flux[b] * here.throughput);
    }
  }
  add_ghosts(img, world, layers.sources);
  return img;
}

}  // namespace

cv::Mat render_splat(const SimWorld& world, const PsfSet& psf, const SceneFaults& faults, const RenderOptions& o) {
  return render_splat_impl(world, psf, nullptr, faults, o);
}

cv::Mat render_splat(const SimWorld& world, const PsfSet& background_psf, const SourcePsf& source_psf,
                     const SceneFaults& faults, const RenderOptions& o) {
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

}  // namespace flarerig::optics
