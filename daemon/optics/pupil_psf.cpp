// Fraunhofer model: the far field of the entrance pupil is its Fourier transform (OpenCV's DFT).
#include "daemon/optics/pupil_psf.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <opencv2/imgproc.hpp>

namespace flarerig::optics {
namespace {

// Smooth zero-mean unit-variance random field with the given correlation length (in samples).
cv::Mat smooth_noise(int n, double corr_samples, std::uint64_t seed) {
  cv::Mat noise(n, n, CV_64F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
  double sigma = std::max(0.5, corr_samples);
  cv::GaussianBlur(noise, noise, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
  cv::Scalar mean, stddev;
  cv::meanStdDev(noise, mean, stddev);
  noise = (noise - mean[0]) / std::max(stddev[0], 1e-12);
  return noise;
}

// Inverse of the standard normal CDF, by bisection (only called once per pupil).
double normal_quantile(double p) {
  double lo = -8, hi = 8;
  for (int i = 0; i < 80; ++i) {
    double mid = (lo + hi) / 2;
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return (lo + hi) / 2;
}

double segment_distance(double u, double v, const Scratch& s) {
  double du = s.u1 - s.u0, dv = s.v1 - s.v0;
  double len2 = du * du + dv * dv;
  double t = len2 > 0 ? std::clamp(((u - s.u0) * du + (v - s.v0) * dv) / len2, 0.0, 1.0) : 0.0;
  double pu = s.u0 + t * du - u, pv = s.v0 + t * dv - v;
  return std::sqrt(pu * pu + pv * pv);
}

void fftshift(cv::Mat& m) {
  int cx = m.cols / 2, cy = m.rows / 2;
  cv::Mat tmp;
  cv::Mat q0(m, cv::Rect(0, 0, cx, cy)), q1(m, cv::Rect(cx, 0, cx, cy));
  cv::Mat q2(m, cv::Rect(0, cy, cx, cy)), q3(m, cv::Rect(cx, cy, cx, cy));
  q0.copyTo(tmp);
  q3.copyTo(q0);
  tmp.copyTo(q3);
  q1.copyTo(tmp);
  q2.copyTo(q1);
  tmp.copyTo(q2);
}

}  // namespace

cv::Mat make_pupil(const LensState& lens, const PupilGrid& grid, double wavelength_nm) {
  const int n = grid.size;
  // Aperture radius in samples: physical aperture is fixed, the sampling of the far field is per band.
  const double radius = n / (2.0 * grid.oversampling) * (kReferenceWavelengthNm / wavelength_nm);
  const double wave_scale = kReferenceWavelengthNm / wavelength_nm;  // phase in radians scales with 1/lambda
  const double c = n / 2.0;

  // Oil: smooth phase and a smooth film mask, defined on the physical glass (in aperture radii).
  cv::Mat phase_field, film_field, ridge_field;
  const OilFilm& oil = lens.oil;
  if (oil.coverage > 0) {
    phase_field = smooth_noise(n, oil.correlation * radius, lens.seed * 31 + 1);
    film_field = smooth_noise(n, 0.25 * radius, lens.seed * 31 + 2);
    if (oil.ridge_period > 0) ridge_field = smooth_noise(n, 0.4 * radius, lens.seed * 31 + 3);
  }
  // Threshold on the unit-normal film field so that `coverage` of the glass lies inside the film.
  const double film_threshold = oil.coverage > 0 ? normal_quantile(1.0 - oil.coverage) : 0.0;

  cv::Mat pupil(n, n, CV_64FC2, cv::Scalar(0, 0));
  for (int y = 0; y < n; ++y) {
    auto* row = pupil.ptr<cv::Vec2d>(y);
    for (int x = 0; x < n; ++x) {
      // Pupil coordinates in aperture radii (physical, wavelength independent).
      double u = (x - c) / radius, v = (y - c) / radius;
      double r2 = u * u + v * v;
      if (r2 > 1.0) continue;
      double amplitude = 1.0;
      for (const auto& d : lens.dust) {
        double du = u - d.u, dv = v - d.v;
        if (du * du + dv * dv < d.radius * d.radius) {
          amplitude = 0;
          break;
        }
      }
      if (amplitude == 0) continue;
      for (const auto& s : lens.scratches) {
        if (segment_distance(u, v, s) < s.width / 2) {
          amplitude = 0.05;
          break;
        }
      }
      double phase = 2 * std::numbers::pi * lens.defocus_waves * wave_scale * (2 * r2 - 1);
      if (oil.coverage > 0 && film_field.at<double>(y, x) > film_threshold) {
        amplitude *= oil.transmission;
        double p = oil.phase_rms_rad * phase_field.at<double>(y, x);
        if (oil.ridge_period > 0) {
          double warp = 0.15 * ridge_field.at<double>(y, x);
          p += 0.6 * std::sin(2 * std::numbers::pi * (u * 0.8 + v * 0.6 + warp) / oil.ridge_period);
        }
        phase += p * wave_scale;
      }
      row[x] = cv::Vec2d(amplitude * std::cos(phase), amplitude * std::sin(phase));
    }
  }
  return pupil;
}

void tilt_pupil(cv::Mat& pupil, double dx_px, double dy_px) {
  const int n = pupil.rows;
  for (int y = 0; y < n; ++y) {
    auto* row = pupil.ptr<cv::Vec2d>(y);
    for (int x = 0; x < pupil.cols; ++x) {
      double a = 2 * std::numbers::pi * (dx_px * x + dy_px * y) / n;
      double ca = std::cos(a), sa = std::sin(a);
      cv::Vec2d p = row[x];
      row[x] = cv::Vec2d(p[0] * ca - p[1] * sa, p[0] * sa + p[1] * ca);
    }
  }
}

cv::Mat raw_intensity(const cv::Mat& pupil) {
  cv::Mat spectrum;
  cv::dft(pupil, spectrum, cv::DFT_COMPLEX_OUTPUT);
  std::vector<cv::Mat> parts;
  cv::split(spectrum, parts);
  cv::Mat intensity;
  cv::magnitude(parts[0], parts[1], intensity);
  cv::multiply(intensity, intensity, intensity);
  return intensity;
}

cv::Mat psf_from_pupil(const cv::Mat& pupil) {
  cv::Mat psf = raw_intensity(pupil);
  fftshift(psf);
  double total = cv::sum(psf)[0];
  if (total > 0) psf /= total;
  return psf;
}

// Shift s of `psf` against `ref` (psf(x) = ref(x - s)) from the slope of the cross-power phase,
// weighted by |k|^2 |cross power| over the lower half band: how a gradient-based registration sees it.
cv::Point2d phase_slope_shift(const cv::Mat& psf, const cv::Mat& ref) {
  cv::Mat a, b, cross;
  cv::dft(psf, a, cv::DFT_COMPLEX_OUTPUT);
  cv::dft(ref, b, cv::DFT_COMPLEX_OUTPUT);
  cv::mulSpectrums(a, b, cross, 0, true);
  const int n = psf.rows;
  double sxx = 0, sxy = 0, syy = 0, bx = 0, by = 0;
  for (int v = 0; v < n; ++v)
    for (int u = 0; u < n; ++u) {
      const double ku = u < n / 2 ? u : u - n, kv = v < n / 2 ? v : v - n;
      const double k2 = ku * ku + kv * kv;
      if (k2 == 0 || k2 > (n / 4.0) * (n / 4.0)) continue;
      const cv::Vec2d c = cross.at<cv::Vec2d>(v, u);
      const double w = std::hypot(c[0], c[1]) * k2;
      const double phase = std::atan2(c[1], c[0]);  // = -2 pi (ku sx + kv sy) / n
      sxx += w * ku * ku;
      sxy += w * ku * kv;
      syy += w * kv * kv;
      bx += w * ku * phase;
      by += w * kv * phase;
    }
  const double det = sxx * syy - sxy * sxy;
  if (!(std::abs(det) > 0)) return {0, 0};
  const double px = (syy * bx - sxy * by) / det, py = (sxx * by - sxy * bx) / det;
  return {-px * n / (2 * std::numbers::pi), -py * n / (2 * std::numbers::pi)};
}

// A random oil film contains a tilt (a weak prism) and asymmetric aberrations that move the image a
// little. The sim promises "the camera did not move => the image did not move", so the PSF is registered
// to the PSF of the same aperture without contamination (`clean_pupil`) with the shift theorem (exact for
// any sub-pixel amount).
cv::Mat register_to_clean(cv::Mat pupil, const cv::Mat& clean_pupil) {
  cv::Mat psf = psf_from_pupil(pupil);
  const cv::Mat ref = psf_from_pupil(clean_pupil);
  for (int iter = 0; iter < 3; ++iter) {
    const cv::Point2d s = phase_slope_shift(psf, ref);
    if (std::hypot(s.x, s.y) < 1e-5) break;
    tilt_pupil(pupil, -s.x, -s.y);
    psf = psf_from_pupil(pupil);
  }
  return psf;
}

bool contaminated(const LensState& lens) {
  return lens.oil.coverage > 0 || !lens.dust.empty() || !lens.scratches.empty();
}

cv::Mat centred_psf(const LensState& lens, const PupilGrid& grid, double wavelength_nm) {
  cv::Mat pupil = make_pupil(lens, grid, wavelength_nm);
  if (!contaminated(lens)) return psf_from_pupil(pupil);
  LensState clean;
  clean.defocus_waves = lens.defocus_waves;
  return register_to_clean(pupil, make_pupil(clean, grid, wavelength_nm));
}

// Radial raised-cosine taper to zero at the edge of the PSF support. The real tail goes on; a square
// cut-off would splat a square of added light around every bright source, with hard edges that look
// like scene structure.
cv::Mat support_taper(int n) {
  cv::Mat w(n, n, CV_64F);
  const double c = n / 2.0, r0 = 0.34 * n, r1 = 0.5 * n;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double r = std::hypot(x - c, y - c);
      const double t = std::clamp((r - r0) / (r1 - r0), 0.0, 1.0);
      w.at<double>(y, x) = 0.5 * (1 + std::cos(std::numbers::pi * t));
    }
  return w;
}

GlassLayer make_glass_layer(const LensState& lens, const PupilGrid& grid, double wavelength_nm) {
  GlassLayer g;
  g.wavelength_nm = wavelength_nm;
  g.radius_samples = grid.size / (2.0 * grid.oversampling) * (kReferenceWavelengthNm / wavelength_nm);
  const OilFilm& oil = lens.oil;
  if (oil.coverage <= 0) return g;
  // The same fields as make_pupil's, drawn over the whole glass (extent in footprint radii) instead of
  // the aperture's square.
  const int m = 2 * static_cast<int>(std::ceil(lens.glass.extent() * g.radius_samples)) + 4;
  g.phase = smooth_noise(m, oil.correlation * g.radius_samples, lens.seed * 31 + 1);
  g.film = smooth_noise(m, 0.25 * g.radius_samples, lens.seed * 31 + 2);
  if (oil.ridge_period > 0) g.ridge = smooth_noise(m, 0.4 * g.radius_samples, lens.seed * 31 + 3);
  g.film_threshold = normal_quantile(1.0 - oil.coverage);
  return g;
}

namespace {

// Bilinear read of a glass field at sample coordinates (x, y) from its top-left.
double sample(const cv::Mat& f, double x, double y) {
  const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, f.cols - 2),
            y0 = std::clamp(static_cast<int>(std::floor(y)), 0, f.rows - 2);
  const double a = std::clamp(x - x0, 0.0, 1.0), b = std::clamp(y - y0, 0.0, 1.0);
  const double* r0 = f.ptr<double>(y0);
  const double* r1 = f.ptr<double>(y0 + 1);
  return (1 - b) * ((1 - a) * r0[x0] + a * r0[x0 + 1]) + b * ((1 - a) * r1[x0] + a * r1[x0 + 1]);
}

}  // namespace

cv::Mat make_pupil(const LensState& lens, const GlassLayer& layer, const PupilGrid& grid, cv::Point2d shift_radii) {
  const int n = grid.size;
  const double radius = layer.radius_samples, c = n / 2.0;
  // Whole glass samples: an interpolated read of a phase screen correlated over ~2 samples would smooth
  // it (less scatter at half-sample shifts than at whole ones), a change of the PSF that is not the
  // footprint's. One sample is 1/64 of the footprint radius at the default grid.
  const cv::Point2d shift(std::round(shift_radii.x * radius) / radius, std::round(shift_radii.y * radius) / radius);
  const double wave_scale = kReferenceWavelengthNm / layer.wavelength_nm;
  const double rim2 = lens.glass.extent() * lens.glass.extent();
  const OilFilm& oil = lens.oil;
  const bool film = oil.coverage > 0 && !layer.film.empty();
  const double gc = layer.film.empty() ? 0 : layer.film.cols / 2.0;
  cv::Mat pupil(n, n, CV_64FC2, cv::Scalar(0, 0));
  for (int y = 0; y < n; ++y) {
    auto* row = pupil.ptr<cv::Vec2d>(y);
    for (int x = 0; x < n; ++x) {
      const double u = (x - c) / radius, v = (y - c) / radius;  // footprint coordinates (the stop)
      const double r2 = u * u + v * v;
      if (r2 > 1.0) continue;
      const double gu = u + shift.x, gv = v + shift.y;  // glass coordinates
      if (gu * gu + gv * gv > rim2) continue;           // beyond the glass: the cat's eye
      double amplitude = 1.0;
      for (const auto& d : lens.dust) {
        const double du = gu - d.u, dv = gv - d.v;
        if (du * du + dv * dv < d.radius * d.radius) {
          amplitude = 0;
          break;
        }
      }
      if (amplitude == 0) continue;
      for (const auto& s : lens.scratches) {
        if (segment_distance(gu, gv, s) < s.width / 2) {
          amplitude = 0.05;
          break;
        }
      }
      double phase =
          2 * std::numbers::pi * lens.defocus_waves * wave_scale * (2 * r2 - 1);  // the lens's own, on the stop
      if (film) {
        const double sx = gc + gu * radius, sy = gc + gv * radius;
        if (sample(layer.film, sx, sy) > layer.film_threshold) {
          amplitude *= oil.transmission;
          double p = oil.phase_rms_rad * sample(layer.phase, sx, sy);
          if (oil.ridge_period > 0) {
            const double warp = 0.15 * sample(layer.ridge, sx, sy);
            p += 0.6 * std::sin(2 * std::numbers::pi * (gu * 0.8 + gv * 0.6 + warp) / oil.ridge_period);
          }
          phase += p * wave_scale;
        }
      }
      row[x] = cv::Vec2d(amplitude * std::cos(phase), amplitude * std::sin(phase));
    }
  }
  return pupil;
}

double footprint_inside_glass(const LensState& lens, cv::Point2d shift) {
  // Area of the unit disc inside the rim disc (radius e) whose centre is |shift| away.
  const double e = lens.glass.extent(), s = std::hypot(shift.x, shift.y);
  if (s + 1 <= e) return 1.0;
  if (s >= e + 1) return 0.0;
  // Lens (two-circle intersection) area, radii 1 and e, centres s apart.
  const double a1 = std::acos(std::clamp((s * s + 1 - e * e) / (2 * s), -1.0, 1.0));
  const double a2 = std::acos(std::clamp((s * s + e * e - 1) / (2 * s * e), -1.0, 1.0));
  const double k = std::max(0.0, (-s + 1 + e) * (s + 1 - e) * (s - 1 + e) * (s + 1 + e));
  const double area = a1 + e * e * a2 - 0.5 * std::sqrt(k);
  return std::clamp(area / std::numbers::pi, 0.0, 1.0);
}

PsfSet make_psf_set(const LensState& lens, const PupilGrid& grid) {
  PsfSet set;
  const cv::Mat taper = support_taper(grid.size);
  for (size_t b = 0; b < 3; ++b) {
    cv::Mat psf = centred_psf(lens, grid, kBandWavelengthsNm[b]).mul(taper);
    psf.convertTo(set.band[b], CV_32F);
    double s = cv::sum(set.band[b])[0];  // renormalise after the float conversion
    set.band[b] /= s;
  }
  return set;
}

PsfSet make_psf_set(const LensState& lens, const std::array<GlassLayer, 3>& layers, const PupilGrid& grid,
                    cv::Point2d shift) {
  PsfSet set;
  set.throughput = footprint_inside_glass(lens, shift);
  if (set.throughput <= 0) {  // the footprint is past the glass's rim: no light at all
    for (auto& b : set.band) b = cv::Mat::zeros(grid.size, grid.size, CV_32F);
    return set;
  }
  const cv::Mat taper = support_taper(grid.size);
  LensState clean;
  clean.defocus_waves = lens.defocus_waves;
  clean.glass = lens.glass;  // the same cat's eye, no contamination: the registration target
  const GlassLayer bare;
  for (size_t b = 0; b < 3; ++b) {
    GlassLayer none = bare;
    none.wavelength_nm = layers[b].wavelength_nm;
    none.radius_samples = layers[b].radius_samples;
    const cv::Mat pupil = make_pupil(lens, layers[b], grid, shift);
    const cv::Mat psf64 =
        (contaminated(lens) ? register_to_clean(pupil, make_pupil(clean, none, grid, shift)) : psf_from_pupil(pupil))
            .mul(taper);
    psf64.convertTo(set.band[b], CV_32F);
    set.band[b] /= cv::sum(set.band[b])[0];
  }
  return set;
}

}  // namespace flarerig::optics
