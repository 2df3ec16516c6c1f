// Decode only what the check reads: the 24 MP clean GT -> oil pairs of the static section written as
// camera-like JPEGs (sRGB, quality 95), then per decode option the decode time, the check's time and
// its error against the camera-motion truth. A check on a frame decoded at 1/r reports 1/r px; the
// error is taken after scaling back (r x the estimate).
#include "bench/static_decode_bench.h"
#include "bench/pair_cache.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <unistd.h>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "daemon/analysis/static_check.h"
#include "daemon/analysis/static_check_input.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/sim_pair.h"

namespace flarerig::bench {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Linear [0, 1] BGR -> 8-bit sRGB JPEG, as a camera writes it.
void write_jpeg(const std::filesystem::path& path, const cv::Mat& linear) {
  cv::Mat clipped = cv::min(cv::max(linear, 0.0), 1.0), encoded(linear.size(), linear.type()), out;
  const float* src = clipped.ptr<float>();
  float* dst = encoded.ptr<float>();
  for (size_t i = 0; i < clipped.total() * clipped.channels(); ++i)
    dst[i] = src[i] <= 0.0031308f ? 12.92f * src[i] : 1.055f * std::pow(src[i], 1.0f / 2.4f) - 0.055f;
  encoded.convertTo(out, CV_8U, 255.0);
  cv::imwrite(path.string(), out, {cv::IMWRITE_JPEG_QUALITY, 95});
}

}  // namespace

void static_decode_bench(int pairs) {
  const cv::Size size(6000, 4000);
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("flarerig-decodebench-{}", ::getpid());
  std::filesystem::create_directories(dir);
  std::mt19937_64 rng(1234);  // the static section's 24 MP pairs
  std::uniform_real_distribution<double> sub(-0.6, 0.6);
  struct Files {
    std::filesystem::path gt, flare;
    optics::Pose truth;
  };
  std::vector<Files> files;
  for (int i = 0; i < pairs; ++i) {
    sim::SimPairSpec s;
    s.size = size;
    s.seed = 100 + static_cast<std::uint64_t>(i);
    s.flare_lens = "oil";
    s.pose = {sub(rng), sub(rng), 0};
    const auto p = cached_pair(s);
    Files f{dir / fmt::format("gt-{}.jpg", i), dir / fmt::format("flare-{}.jpg", i), s.pose};
    write_jpeg(f.gt, p.gt);
    write_jpeg(f.flare, p.flare);
    files.push_back(f);
  }
  std::printf(
      "\n### The static check on a reduced decode, 6000x4000 JPEG (sRGB, quality 95), clean GT -> oil, %d pairs\n\n",
      pairs);
  std::printf(
      "| decode | decoded size | decode ms (both frames) | check ms | decode + check ms | mean error px "
      "(full-resolution px) | max error px | failed |\n"
      "|---|---|---:|---:|---:|---:|---:|---:|\n");
  struct Option {
    const char* name;
    DecodeOptions o;
  };
  const Option options[] = {{"full, colour (load_linear_image)", {1, false}},
                            {"full, luminance only (load_for_static_check)", {1, true}},
                            {"1/2 (DCT scaling), luminance", {2, true}},
                            {"1/4 (DCT scaling), luminance", {4, true}}};
  for (const auto& opt : options) {
    double decode_ms = 0, check_ms = 0, sum = 0, mx = 0;
    int failed = 0, n = 0;
    cv::Size decoded;
    for (const auto& f : files) {
      auto t0 = Clock::now();
      auto gt = load_linear_image(f.gt, opt.o);
      auto fl = load_linear_image(f.flare, opt.o);
      decode_ms += ms_since(t0);
      if (!gt || !fl) {
        ++failed;
        continue;
      }
      decoded = gt->image.linear.size();
      t0 = Clock::now();
      auto r = check_static_at_reduction(gt->image.linear, fl->image.linear, gt->reduce);
      check_ms += ms_since(t0);
      if (!r) {
        ++failed;
        continue;
      }
      const double e = std::hypot(r->dx - f.truth.dx, r->dy - f.truth.dy);
      sum += e;
      mx = std::max(mx, e);
      ++n;
    }
    const double k = static_cast<double>(files.size());
    std::printf("| %s | %dx%d | %.0f | %.0f | %.0f | %.4f | %.4f | %d |\n", opt.name, decoded.width, decoded.height,
                decode_ms / k, check_ms / k, (decode_ms + check_ms) / k, n ? sum / n : 0.0, mx, failed);
    std::fflush(stdout);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace flarerig::bench
