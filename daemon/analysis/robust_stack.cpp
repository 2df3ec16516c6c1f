// Rows in parallel (cv::parallel_for_); each pixel sorts at most a few tens of values.
#include "daemon/analysis/robust_stack.h"

#include <algorithm>
#include <cmath>

namespace flarerig {

RobustStack robust_stack(const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& usable,
                         const cv::Mat& fallback, const RobustStackOptions& o) {
  RobustStack out;
  out.estimate = fallback.clone();
  out.support = cv::Mat::zeros(fallback.size(), CV_8U);
  const int channels = fallback.channels(), cols = fallback.cols;
  const size_t n = images.size();
  cv::parallel_for_(cv::Range(0, fallback.rows), [&](const cv::Range& rows) {
    std::vector<const float*> in(n);
    std::vector<const unsigned char*> ok(n);
    std::vector<float> values(n);
    for (int y = rows.start; y < rows.end; ++y) {
      for (size_t i = 0; i < n; ++i) in[i] = images[i].ptr<float>(y), ok[i] = usable[i].ptr<unsigned char>(y);
      float* est = out.estimate.ptr<float>(y);
      unsigned char* sup = out.support.ptr<unsigned char>(y);
      for (int x = 0; x < cols; ++x) {
        size_t count = 0;
        for (size_t i = 0; i < n; ++i) count += ok[i][x] ? 1 : 0;
        sup[x] = static_cast<unsigned char>(std::min<size_t>(count, 255));
        if (count == 0) continue;
        for (int c = 0; c < channels; ++c) {
          size_t m = 0;
          for (size_t i = 0; i < n; ++i)
            if (ok[i][x]) values[m++] = in[i][x * channels + c];
          std::sort(values.begin(), values.begin() + static_cast<long>(m));
          double v;
          if (o.trimmed_mean) {
            size_t drop = static_cast<size_t>(std::floor(o.trim_fraction * static_cast<double>(m)));
            if (2 * drop >= m) drop = (m - 1) / 2;
            double sum = 0;  // double: a stack of 24 MP float frames is summed per pixel, never across pixels
            for (size_t i = drop; i < m - drop; ++i) sum += values[i];
            v = sum / static_cast<double>(m - 2 * drop);
          } else {
            v = (m % 2) ? values[m / 2] : 0.5 * (static_cast<double>(values[m / 2 - 1]) + values[m / 2]);
          }
          est[x * channels + c] = static_cast<float>(v);
        }
      }
    }
  });
  return out;
}

}  // namespace flarerig
