// A block's band-pass, noise, flare warp and weighted normal equations (double accumulation per block).
#include "daemon/analysis/alignment_block.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "daemon/analysis/reduced_level.h"

namespace flarerig {
namespace {

// Gaussian pre-smoothing (optional) minus a blur of highpass_sigma; `low` gets the blur (the local mean).
void band_pass(const cv::Mat& lum, const AlignmentBand& band, cv::Mat& bp, cv::Mat& low) {
  cv::Mat s;
  if (band.smooth_sigma > 0)
    cv::GaussianBlur(lum, s, cv::Size(), band.smooth_sigma, band.smooth_sigma, cv::BORDER_REFLECT);
  else
    s = lum;
  cv::GaussianBlur(s, low, cv::Size(), band.highpass_sigma, band.highpass_sigma, cv::BORDER_REFLECT);
  bp = s - low;
}

// The fourth-order central difference (1, -8, 0, 8, -1) / 12: flat to a higher frequency than (x+1 - x-1) / 2,
// so the Gauss-Newton steps are right for the fine band's structure too (fewer iterations).
const cv::Mat kDerivative = (cv::Mat_<float>(1, 5) << 1.f / 12, -8.f / 12, 0, 8.f / 12, -1.f / 12);
constexpr double kDerivativeNoiseGain = 130.0 / 144.0;  // sum of its squared taps: var(d/dx noise) / var(noise)

cv::Mat central_x(const cv::Mat& m) {
  cv::Mat out;
  cv::filter2D(m, out, CV_32F, kDerivative, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
  return out;
}
cv::Mat central_y(const cv::Mat& m) {
  cv::Mat out;
  cv::filter2D(m, out, CV_32F, kDerivative.t(), cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
  return out;
}

// Full-resolution window of a mask given at 1 / factor (nearest block).
cv::Mat mask_window(const cv::Mat& mask, int factor, cv::Rect window) {
  cv::Mat out(window.size(), CV_8U, cv::Scalar(0));
  if (mask.empty()) return out;
  for (int y = 0; y < window.height; ++y) {
    const uchar* in = mask.ptr<uchar>(std::clamp((window.y + y) / factor, 0, mask.rows - 1));
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < window.width; ++x) o[x] = in[std::clamp((window.x + x) / factor, 0, mask.cols - 1)];
  }
  return out;
}

// dst (block pixel) -> src (flare crop pixel) for the motion.
cv::Matx23d block_to_crop(const BlockMotion& m, cv::Rect rect, cv::Point origin) {
  const double c = std::cos(m.theta), s = std::sin(m.theta);
  const double ox = rect.x - m.centre.x, oy = rect.y - m.centre.y;
  return {c, -s, c * ox - s * oy + m.centre.x + m.t.x - origin.x,
          s, c,  s * ox + c * oy + m.centre.y + m.t.y - origin.y};
}

// Cubic B-spline interpolation (Unser; Thevenaz, Blu & Unser 2000): the crop is turned into spline
// coefficients once (a separable recursive prefilter), then sampled with the B-spline's 4 x 4 weights.
// Not cv::warpAffine: it rounds positions to 1/32 px (INTER_TAB_SIZE), a step the fit would see as motion;
// not Keys' cubic convolution either: its smoothing depends on the fractional position, which biases a
// sub-pixel shift towards half a pixel by ~0.01 px.
void spline_prefilter_line(float* c, int n, int stride) {
  if (n < 2) return;
  const double z = std::sqrt(3.0) - 2.0, lambda = 6.0;
  for (int k = 0; k < n; ++k) c[k * stride] = static_cast<float>(c[k * stride] * lambda);
  // Causal initialisation (mirror boundary), truncated where z^k is negligible.
  double sum = c[0], zk = z;
  const int horizon = std::min(n, 24);
  for (int k = 1; k < horizon; ++k, zk *= z) sum += zk * c[k * stride];
  c[0] = static_cast<float>(sum);
  for (int k = 1; k < n; ++k) c[k * stride] = static_cast<float>(c[k * stride] + z * c[(k - 1) * stride]);
  c[(n - 1) * stride] = static_cast<float>(z / (z * z - 1.0) * (c[(n - 1) * stride] + z * c[(n - 2) * stride]));
  for (int k = n - 2; k >= 0; --k) c[k * stride] = static_cast<float>(z * (c[(k + 1) * stride] - c[k * stride]));
}

cv::Mat spline_coefficients(const cv::Mat& image) {
  cv::Mat c = image.clone(), t;
  for (int y = 0; y < c.rows; ++y) spline_prefilter_line(c.ptr<float>(y), c.cols, 1);
  cv::transpose(c, t);  // the columns as rows: contiguous memory
  for (int y = 0; y < t.rows; ++y) spline_prefilter_line(t.ptr<float>(y), t.cols, 1);
  cv::transpose(t, c);
  return c;
}

inline void spline_weights(float t, float w[4]) {
  const float u = 1 - t, t2 = t * t, t3 = t2 * t;
  w[0] = u * u * u * (1.f / 6);
  w[1] = (4 - 6 * t2 + 3 * t3) * (1.f / 6);
  w[2] = (1 + 3 * t + 3 * t2 - 3 * t3) * (1.f / 6);
  w[3] = t3 * (1.f / 6);
}

// The spline coefficients sampled at the block's pixels through `a` (dst -> src).
cv::Mat warp_exact(const cv::Mat& coeff, const cv::Matx23d& a, cv::Size size) {
  cv::Mat out(size, CV_32F);
  const int step = static_cast<int>(coeff.step1());
  for (int y = 0; y < size.height; ++y) {
    float* o = out.ptr<float>(y);
    double sx = a(0, 1) * y + a(0, 2), sy = a(1, 1) * y + a(1, 2);  // advanced by a column per pixel
    for (int x = 0; x < size.width; ++x, sx += a(0, 0), sy += a(1, 0)) {
      const double fx = std::floor(sx), fy = std::floor(sy);
      const int ix = std::clamp(static_cast<int>(fx) - 1, 0, coeff.cols - 4),
                iy = std::clamp(static_cast<int>(fy) - 1, 0, coeff.rows - 4);
      float wx[4], wy[4];  // positions in double (they reach thousands of px), weights and sums in float
      spline_weights(static_cast<float>(sx - fx), wx);
      spline_weights(static_cast<float>(sy - fy), wy);
      const float* p = coeff.ptr<float>(iy) + ix;
      float v = 0;
      for (int j = 0; j < 4; ++j, p += step) v += wy[j] * (wx[0] * p[0] + wx[1] * p[1] + wx[2] * p[2] + wx[3] * p[3]);
      o[x] = v;
    }
  }
  return out;
}

bool corners_inside(const cv::Matx23d& a, cv::Size block, cv::Size crop, double margin) {
  for (const cv::Point2d p : {cv::Point2d(0, 0), cv::Point2d(block.width - 1, 0), cv::Point2d(0, block.height - 1),
                              cv::Point2d(block.width - 1, block.height - 1)}) {
    const double x = a(0, 0) * p.x + a(0, 1) * p.y + a(0, 2), y = a(1, 0) * p.x + a(1, 1) * p.y + a(1, 2);
    if (x < margin || y < margin || x > crop.width - 1 - margin || y > crop.height - 1 - margin) return false;
  }
  return true;
}

// Per pixel: w * noise-structure of the rotation Jacobian column, added to a 3x3 (t_x, t_y, theta*lever).
inline void add_position_matrix(cv::Matx33d& m, double w, double X, double Y) {
  m(0, 0) += w;
  m(1, 1) += w;
  m(0, 2) -= w * Y;
  m(1, 2) += w * X;
  m(2, 2) += w * (X * X + Y * Y);
}

inline void symmetrise(cv::Matx33d& m) {
  m(1, 0) = m(0, 1);
  m(2, 0) = m(0, 2);
  m(2, 1) = m(1, 2);
}

}  // namespace

BandGains band_gains(const AlignmentBand& band) {
  BandGains g;
  g.margin = static_cast<int>(std::ceil(3 * band.highpass_sigma + 3 * band.smooth_sigma)) + 2;
  const int n = 2 * g.margin + 1;
  cv::Mat impulse(n, n, CV_32F, cv::Scalar(0));
  impulse.at<float>(g.margin, g.margin) = 1;
  cv::Mat bp, low;
  band_pass(impulse, band, bp, low);
  g.value_gain = cv::norm(bp, cv::NORM_L2SQR);
  g.gradient_gain = cv::norm(central_x(bp), cv::NORM_L2SQR);
  return g;
}

bool BlockFit::prepare_gt(const PooledAlignmentInput& in, cv::Rect r, const BandGains& gains) {
  rect = r;
  const int m = gains.margin;
  const cv::Rect padded(r.x - m, r.y - m, r.width + 2 * m, r.height + 2 * m), inner(m, m, r.width, r.height);
  const cv::Mat lum = luminance_window(in.gt, padded);
  cv::Mat bp, low;
  band_pass(lum, in.band, bp, low);
  bp_ = bp(inner).clone();
  gx_ = central_x(bp)(inner).clone();
  gy_ = central_y(bp)(inner).clone();
  raw_gx_ = central_x(lum)(inner).clone();
  raw_gy_ = central_y(lum)(inner).clone();
  cv::Mat var(padded.size(), CV_32F);
  for (int y = 0; y < padded.height; ++y) {
    const float* l = low.ptr<float>(y);
    float* v = var.ptr<float>(y);
    for (int x = 0; x < padded.width; ++x) v[x] = static_cast<float>(in.gt_noise.variance(l[x]));
  }
  var_gt_ = var(inner).clone();
  // var(bp(noise)) = bp^2 * var ~ value_gain * var: the variance map is already smooth (it follows the
  // local mean), so the squared kernel's own smoothing is left out (a 23 x 23 convolution per block).
  dvx_ = central_x(var)(inner) * gains.value_gain;
  dvy_ = central_y(var)(inner) * gains.value_gain;
  // The mask grows by the band-pass's reach: a clipped source's ringing must not enter the fit.
  cv::Mat mask = mask_window(in.ignore, in.ignore_factor, padded);
  const int grow = static_cast<int>(std::ceil(2 * in.band.highpass_sigma + in.band.smooth_sigma));
  if (grow > 0)
    cv::dilate(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * grow + 1, 2 * grow + 1)));
  valid_ = mask(inner) == 0;
  usable_ = cv::countNonZero(valid_);
  crb_done_ = false;
  crb_info_ = cv::Matx33d::zeros();
  return usable_ >= r.area() / 4;
}

void BlockFit::prepare_flare(const PooledAlignmentInput& in, const BlockMotion& m, const BandGains& gains) {
  // Bounding box of the block mapped into the flare frame, grown by the filter margin and some slack.
  const cv::Matx23d a0 = block_to_crop(m, rect, {0, 0});
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const cv::Point2d p : {cv::Point2d(0, 0), cv::Point2d(rect.width - 1, 0), cv::Point2d(0, rect.height - 1),
                              cv::Point2d(rect.width - 1, rect.height - 1)}) {
    const double x = a0(0, 0) * p.x + a0(0, 1) * p.y + a0(0, 2), y = a0(1, 0) * p.x + a0(1, 1) * p.y + a0(1, 2);
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  const int slack = gains.margin + 3;  // the filter margin, and 3 px of travel before the crop is read again
  cv::Rect crop(static_cast<int>(std::floor(x0)) - slack, static_cast<int>(std::floor(y0)) - slack, 0, 0);
  crop.width = static_cast<int>(std::ceil(x1)) + slack + 1 - crop.x;
  crop.height = static_cast<int>(std::ceil(y1)) + slack + 1 - crop.y;
  crop &= cv::Rect(0, 0, in.flare.cols, in.flare.rows);
  flare_origin_ = crop.tl();
  if (crop.width < 8 || crop.height < 8) {
    flare_bp_.release();
    return;
  }
  const cv::Mat lum = luminance_window(in.flare, crop);
  cv::Mat low;
  cv::Mat bp;
  band_pass(lum, in.band, bp, low);
  flare_bp_ = spline_coefficients(bp);
  // The flare frame's noise at each block pixel: its local mean, warped once (the motion barely changes it).
  cv::Mat low_w;
  cv::warpAffine(low, low_w, block_to_crop(m, rect, flare_origin_), rect.size(),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  var_fl_.create(rect.size(), CV_32F);
  for (int y = 0; y < rect.height; ++y) {
    const float* l = low_w.ptr<float>(y);
    float* v = var_fl_.ptr<float>(y);
    for (int x = 0; x < rect.width; ++x) v[x] = static_cast<float>(in.flare_noise.variance(l[x]));
  }
  if (crb_done_) return;
  // The bound: unfiltered derivatives, their noise energy subtracted pixel by pixel.
  for (int y = 0; y < rect.height; ++y) {
    const float *gx = raw_gx_.ptr<float>(y), *gy = raw_gy_.ptr<float>(y), *vg = var_gt_.ptr<float>(y),
                *vf = var_fl_.ptr<float>(y);
    const uchar* ok = valid_.ptr<uchar>(y);
    const double Y = (rect.y + y - m.centre.y) / m.lever;
    for (int x = 0; x < rect.width; ++x) {
      if (!ok[x]) continue;
      const double w = 1.0 / (static_cast<double>(vg[x]) + vf[x]);
      const double X = (rect.x + x - m.centre.x) / m.lever;
      const double jx = gx[x], jy = gy[x], jt = -jx * Y + jy * X;
      crb_info_(0, 0) += w * jx * jx;
      crb_info_(0, 1) += w * jx * jy;
      crb_info_(0, 2) += w * jx * jt;
      crb_info_(1, 1) += w * jy * jy;
      crb_info_(1, 2) += w * jy * jt;
      crb_info_(2, 2) += w * jt * jt;
      cv::Matx33d n = cv::Matx33d::zeros();
      add_position_matrix(n, -w * kDerivativeNoiseGain * vg[x], X, Y);
      crb_info_ += n;
    }
  }
  symmetrise(crb_info_);
  crb_done_ = true;
  raw_gx_.release();
  raw_gy_.release();
}

BlockNormalEquations BlockFit::accumulate(const PooledAlignmentInput&, const BlockMotion& m, const BandGains& gains) {
  BlockNormalEquations out;
  if (flare_bp_.empty()) return out;
  const cv::Matx23d a = block_to_crop(m, rect, flare_origin_);
  if (!corners_inside(a, rect.size(), flare_bp_.size(), gains.margin + 2.0)) return out;
  const cv::Mat fw = warp_exact(flare_bp_, a, rect.size());
  // The block's contrast ratio first (dirty glass transmits less; flare never adds band-passed structure
  // here), with the GT's own noise energy taken out of the denominator so noise does not shrink it.
  const double vg_gain = gains.value_gain;
  double num = 0, den = 0;
  for (int y = 0; y < rect.height; ++y) {
    const float *f = fw.ptr<float>(y), *g = bp_.ptr<float>(y), *vg = var_gt_.ptr<float>(y), *vf = var_fl_.ptr<float>(y);
    const uchar* ok = valid_.ptr<uchar>(y);
    for (int x = 0; x < rect.width; ++x) {
      if (!ok[x]) continue;
      const double w = 1.0 / (vg_gain * (static_cast<double>(vf[x]) + alpha_ * alpha_ * vg[x]));
      num += w * f[x] * g[x];
      den += w * (static_cast<double>(g[x]) * g[x] - vg_gain * vg[x]);
    }
  }
  if (den > 0 && num > 0) alpha_ = std::clamp(num / den, 0.05, 20.0);
  out.alpha = alpha_;
  // The Jacobian is the GT's gradient only: the flare frame's gradient would carry the structure the flare
  // adds (streaks, halo speckle), which is also in the residual and would pull the fit (tried: 0.006 ->
  // 0.038 px on noiseless sim pairs). The GT's own noise is in both, though: E[d/dx bp(n) * bp(n)] =
  // 1/2 d/dx var(bp(n)) is not zero where shot noise follows the scene (tenths of a pixel at 5 e-), and
  // its expectation, from the noise model, is taken out of the score.
  const double al = alpha_, gg = gains.gradient_gain;
  for (int y = 0; y < rect.height; ++y) {
    const float *f = fw.ptr<float>(y), *g = bp_.ptr<float>(y), *gx = gx_.ptr<float>(y), *gy = gy_.ptr<float>(y);
    const float *vg = var_gt_.ptr<float>(y), *vf = var_fl_.ptr<float>(y), *dvx = dvx_.ptr<float>(y),
                *dvy = dvy_.ptr<float>(y);
    const uchar* ok = valid_.ptr<uchar>(y);
    const double Y = (rect.y + y - m.centre.y) / m.lever;
    for (int x = 0; x < rect.width; ++x) {
      if (!ok[x]) continue;
      const double w = 1.0 / (vg_gain * (static_cast<double>(vf[x]) + al * al * vg[x]));
      const double X = (rect.x + x - m.centre.x) / m.lever;
      const double bx = 0.5 * w * al * al * dvx[x], by = 0.5 * w * al * al * dvy[x];  // minus the self-noise term
      out.score[0] += bx;
      out.score[1] += by;
      out.score[2] += -bx * Y + by * X;
      const double e = f[x] - al * g[x];
      const double jx = al * gx[x], jy = al * gy[x], jt = -jx * Y + jy * X;
      out.h(0, 0) += w * jx * jx;
      out.h(0, 1) += w * jx * jy;
      out.h(0, 2) += w * jx * jt;
      out.h(1, 1) += w * jy * jy;
      out.h(1, 2) += w * jy * jt;
      out.h(2, 2) += w * jt * jt;
      out.score[0] += w * jx * e;
      out.score[1] += w * jy * e;
      out.score[2] += w * jt * e;
      out.chi2 += w * e * e;
      out.flare_energy += w * (static_cast<double>(f[x]) * f[x] - vg_gain * vf[x]);
      out.gt_energy += w * al * al * (static_cast<double>(g[x]) * g[x] - vg_gain * vg[x]);
      add_position_matrix(out.h_noise, w * al * al * gg * vg[x], X, Y);
      ++out.pixels;
    }
  }
  symmetrise(out.h);
  symmetrise(out.h_noise);
  out.ok = true;
  return out;
}

}  // namespace flarerig
