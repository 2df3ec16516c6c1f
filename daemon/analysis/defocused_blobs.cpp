// Blob response (DoG) above the noise, then per blob the share of its energy at fine scales.
#include "daemon/analysis/defocused_blobs.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "daemon/analysis/noise_model.h"

namespace flarerig {
namespace {

// A ghost or bokeh disc is several pixels across and soft; a lit window is small and sharp: the blob band
// (a DoG of 3 and 10 px) barely sees single windows, and the sharpness test rejects whole facades.
constexpr double kBlobInner = 3.0, kBlobOuter = 10.0, kFine = 1.0;
constexpr int kMinArea = 40;

cv::Mat blur(const cv::Mat& m, double s) {
  cv::Mat out;
  cv::GaussianBlur(m, out, cv::Size(), s, s, cv::BORDER_REFLECT);
  return out;
}

// Noise gain of a linear filter: sum of its squared impulse response.
template <class F>
double noise_gain(F filter) {
  const int n = 41;
  cv::Mat impulse(n, n, CV_32F, cv::Scalar(0));
  impulse.at<float>(n / 2, n / 2) = 1;
  return cv::norm(filter(impulse), cv::NORM_L2SQR);
}

}  // namespace

cv::Mat defocused_blob_mask(const cv::Mat& lum, const cv::Mat& ignore, const DefocusedBlobOptions& o) {
  cv::Mat out(lum.size(), CV_8U, cv::Scalar(0));
  if (lum.empty()) return out;
  const SensorNoise noise = estimate_sensor_noise(lum);
  const cv::Mat local = blur(lum, kBlobOuter);
  const cv::Mat dog = blur(lum, kBlobInner) - local;
  const cv::Mat fine = lum - blur(lum, kFine);
  const double dog_gain =
      noise_gain([](const cv::Mat& m) { return cv::Mat(blur(m, kBlobInner) - blur(m, kBlobOuter)); });
  const double fine_gain = noise_gain([](const cv::Mat& m) { return cv::Mat(m - blur(m, kFine)); });
  cv::Mat candidate(lum.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < lum.rows; ++y) {
    const float *d = dog.ptr<float>(y), *l = local.ptr<float>(y);
    const uchar* ig = ignore.empty() ? nullptr : ignore.ptr<uchar>(y);
    uchar* c = candidate.ptr<uchar>(y);
    for (int x = 0; x < lum.cols; ++x)
      c[x] = (!ig || !ig[x]) && d[x] > o.min_contrast_sigma * std::sqrt(dog_gain * noise.variance(l[x])) ? 255 : 0;
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(candidate, labels, stats, centroids, 8, CV_32S);
  struct Blob {
    int label;
    double sharpness;
    int area;
  };
  std::vector<Blob> blobs;
  std::vector<double> fine_energy(static_cast<size_t>(n), 0), blob_energy(static_cast<size_t>(n), 0),
      noise_energy(static_cast<size_t>(n), 0);
  for (int y = 0; y < lum.rows; ++y) {
    const int* lb = labels.ptr<int>(y);
    const float *f = fine.ptr<float>(y), *d = dog.ptr<float>(y), *l = local.ptr<float>(y);
    for (int x = 0; x < lum.cols; ++x) {
      if (lb[x] <= 0) continue;
      const auto k = static_cast<size_t>(lb[x]);
      fine_energy[k] += static_cast<double>(f[x]) * f[x];
      noise_energy[k] += fine_gain * noise.variance(l[x]);
      blob_energy[k] += static_cast<double>(d[x]) * d[x];
    }
  }
  for (int k = 1; k < n; ++k) {
    const int area = stats.at<int>(k, cv::CC_STAT_AREA);
    if (area < kMinArea) continue;
    const auto i = static_cast<size_t>(k);
    const double sharp = std::max(0.0, fine_energy[i] - noise_energy[i]) / std::max(blob_energy[i], 1e-30);
    if (sharp <= o.max_sharpness) blobs.push_back({k, sharp, area});
  }
  std::sort(blobs.begin(), blobs.end(), [](const Blob& a, const Blob& b) { return a.sharpness < b.sharpness; });
  const double budget = o.max_fraction * static_cast<double>(lum.total());
  double used = 0;
  std::vector<uchar> keep(static_cast<size_t>(n), 0);
  for (const auto& b : blobs) {
    if (used + b.area > budget) break;
    keep[static_cast<size_t>(b.label)] = 255;
    used += b.area;
  }
  for (int y = 0; y < lum.rows; ++y) {
    const int* lb = labels.ptr<int>(y);
    uchar* o8 = out.ptr<uchar>(y);
    for (int x = 0; x < lum.cols; ++x) o8[x] = lb[x] > 0 ? keep[static_cast<size_t>(lb[x])] : 0;
  }
  if (o.grow_px > 0)
    cv::dilate(out, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.grow_px + 1, 2 * o.grow_px + 1)));
  return out;
}

}  // namespace flarerig
