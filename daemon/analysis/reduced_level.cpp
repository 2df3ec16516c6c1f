// Block mean / max luminance in one parallel pass, so the check never builds a full-resolution luminance.
#include "daemon/analysis/reduced_level.h"

#include <algorithm>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

constexpr float kB = 0.0722f, kG = 0.7152f, kR = 0.2126f;  // BGR, the weights of to_luminance

}  // namespace

ReducedLevel reduce_level(const cv::Mat& input, int factor) {
  ReducedLevel out;
  out.factor = std::max(1, factor);
  cv::Mat image = input;
  if (image.depth() != CV_32F) input.convertTo(image, CV_32F);
  if (out.factor == 1 || (image.channels() != 1 && image.channels() != 3)) {
    out.factor = 1;
    out.mean = to_luminance(image);
    out.max = out.mean;
    return out;
  }
  const int f = out.factor, w = image.cols / f, h = image.rows / f, ch = image.channels();
  out.mean.create(h, w, CV_32F);
  out.max.create(h, w, CV_32F);
  const float inv = 1.0f / static_cast<float>(f * f);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
    std::vector<float> sum(static_cast<size_t>(w)), mx(static_cast<size_t>(w));
    for (int y = rows.start; y < rows.end; ++y) {
      std::fill(sum.begin(), sum.end(), 0.0f);
      std::fill(mx.begin(), mx.end(), -1e30f);
      for (int dy = 0; dy < f; ++dy) {
        const float* p = image.ptr<float>(y * f + dy);
        for (int x = 0; x < w; ++x) {
          float s = 0, m = mx[static_cast<size_t>(x)];
          for (int dx = 0; dx < f; ++dx) {
            const float* q = p + (x * f + dx) * ch;
            const float l = ch == 3 ? kB * q[0] + kG * q[1] + kR * q[2] : q[0];
            s += l;
            m = std::max(m, l);
          }
          sum[static_cast<size_t>(x)] += s;
          mx[static_cast<size_t>(x)] = m;
        }
      }
      float* om = out.mean.ptr<float>(y);
      float* ox = out.max.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        om[x] = sum[static_cast<size_t>(x)] * inv;
        ox[x] = mx[static_cast<size_t>(x)];
      }
    }
  });
  return out;
}

cv::Mat luminance_window(const cv::Mat& image, cv::Rect window) { return to_luminance(image(window)); }

}  // namespace flarerig
