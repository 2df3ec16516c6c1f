// Flare7K's PSNR, SSIM and masked PSNRs on 8-bit sRGB images (flare7k_metrics.h; docs/dataset.md).
#include "daemon/dataset/flare7k_metrics.h"

#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace flarerig::flare7k {

cv::Mat encode_srgb_float(const cv::Mat& linear) {
  cv::Mat f;
  linear.convertTo(f, CV_32F);
  cv::Mat clipped = cv::min(cv::max(f, 0.0), 1.0);
  cv::Mat encoded(clipped.size(), clipped.type());
  const int n = static_cast<int>(clipped.total() * clipped.channels());
  const float* src = clipped.ptr<float>();
  float* dst = encoded.ptr<float>();
  // The same float arithmetic as write_png8_srgb (drivers/core/image_io.cpp): export and eval agree bit for bit.
  for (int i = 0; i < n; ++i) {
    const float v = src[i];
    dst[i] = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
  }
  return encoded;
}

cv::Mat encode_srgb8(const cv::Mat& linear) {
  if (linear.depth() == CV_8U) return linear.clone();  // already encoded
  cv::Mat out;
  encode_srgb_float(linear).convertTo(out, CV_8U, 255.0);
  return out;
}

double psnr(const cv::Mat& gt8, const cv::Mat& pred8) {
  CV_Assert(gt8.size() == pred8.size() && gt8.type() == pred8.type());
  cv::Mat a, b;
  gt8.convertTo(a, CV_64F);
  pred8.convertTo(b, CV_64F);
  const cv::Mat d = a - b;
  const double mse = cv::sum(d.mul(d)).dot(cv::Scalar::all(1)) / static_cast<double>(d.total() * d.channels());
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 / mse);
}

namespace {

// One channel (CV_64F) of skimage's structural_similarity with a 7x7 uniform window.
double ssim_channel(const cv::Mat& x, const cv::Mat& y) {
  constexpr int win = 7, pad = (win - 1) / 2;
  constexpr double np = win * win, cov_norm = np / (np - 1);
  constexpr double C1 = (0.01 * 255) * (0.01 * 255), C2 = (0.03 * 255) * (0.03 * 255);
  // Mean over the window; the border mode never matters: the border pad is cut before the mean.
  auto box = [](const cv::Mat& m) {
    cv::Mat out;
    cv::boxFilter(m, out, CV_64F, cv::Size(win, win), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
    return out;
  };
  const cv::Mat ux = box(x), uy = box(y), uxx = box(x.mul(x)), uyy = box(y.mul(y)), uxy = box(x.mul(y));
  const cv::Mat vx = cov_norm * (uxx - ux.mul(ux)), vy = cov_norm * (uyy - uy.mul(uy)),
                vxy = cov_norm * (uxy - ux.mul(uy));
  const cv::Mat a1 = 2 * ux.mul(uy) + C1, a2 = 2 * vxy + C2, b1 = ux.mul(ux) + uy.mul(uy) + C1, b2 = vx + vy + C2;
  cv::Mat s;
  cv::divide(a1.mul(a2), b1.mul(b2), s);
  return cv::mean(s(cv::Rect(pad, pad, s.cols - 2 * pad, s.rows - 2 * pad)))[0];
}

}  // namespace

double ssim(const cv::Mat& gt8, const cv::Mat& pred8) {
  CV_Assert(gt8.size() == pred8.size() && gt8.type() == pred8.type());
  if (gt8.cols < 7 || gt8.rows < 7) return std::nan("");
  std::vector<cv::Mat> a, b;
  cv::split(gt8, a);
  cv::split(pred8, b);
  double sum = 0;
  for (size_t c = 0; c < a.size(); ++c) {
    cv::Mat x, y;
    a[c].convertTo(x, CV_64F);
    b[c].convertTo(y, CV_64F);
    sum += ssim_channel(x, y);
  }
  return sum / static_cast<double>(a.size());
}

Regions regions_from_mask(const cv::Mat& mask) {
  CV_Assert(mask.type() == CV_8UC3);
  std::vector<cv::Mat> bgr;
  cv::split(mask, bgr);
  Regions r;
  cv::Mat streak8;
  cv::subtract(bgr[2], bgr[1], streak8, cv::noArray(), CV_16S);  // numpy uint8: R - G wraps modulo 256
  streak8 = streak8 & 0xFF;
  streak8.convertTo(r.streak, CV_64F, 1.0 / 255);
  bgr[1].convertTo(r.glare, CV_64F, 1.0 / 255);
  cv::Mat not_blue;
  bgr[0].convertTo(not_blue, CV_64F, -1.0, 255.0);  // (255 - B) exactly, then / 255 as numpy does
  r.global = not_blue / 255.0;
  return r;
}

MaskedPsnr masked_psnr(const cv::Mat& gt8, const cv::Mat& pred8, const cv::Mat& weight) {
  CV_Assert(gt8.size() == pred8.size() && gt8.size() == weight.size() && weight.channels() == 1);
  MaskedPsnr m;
  cv::Mat w;
  weight.convertTo(w, CV_64F);
  m.area_px = cv::sum(w)[0];
  if (!(m.area_px > 0)) {
    m.db = m.evaluate_py_db = std::nan("");
    return m;
  }
  cv::Mat a, b;
  gt8.convertTo(a, CV_64F);
  pred8.convertTo(b, CV_64F);
  cv::Mat d = a - b;
  cv::Mat w3;
  cv::merge(std::vector<cv::Mat>(static_cast<size_t>(d.channels()), w), w3);
  d = d.mul(w3);  // (gt*w - pred*w) = (gt - pred)*w
  const double sse = cv::sum(d.mul(d)).dot(cv::Scalar::all(1));
  const double values = static_cast<double>(d.total() * d.channels());
  auto db_for_area = [&](double area) {
    const double mse = sse / values / (255.0 * 255.0 * area);
    return mse == 0 ? std::numeric_limits<double>::infinity() : 10.0 * std::log10(1.0 / mse);
  };
  m.db = db_for_area(m.area_px / static_cast<double>(d.total()));
  m.evaluate_py_db = db_for_area(m.area_px / (512.0 * 512.0));
  return m;
}

}  // namespace flarerig::flare7k
