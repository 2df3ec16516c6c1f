// Shared by the synth suites: scratch folders, black backgrounds, sim options, and the log-domain NCC of
// the scattering layer around two sources (the similarity-effect measure of the MR / MRP tests).
#pragma once
#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/synth/synth_context.h"

namespace flarerig::synth::synth_test {

inline std::filesystem::path fresh_dir(const std::string& name) {
  const std::filesystem::path d =
      std::filesystem::temp_directory_path() / ("flarerig_synth_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline std::filesystem::path black_backgrounds(const std::string& name, int side = 560) {
  const std::filesystem::path d = fresh_dir(name);
  cv::imwrite((d / "black.png").string(), cv::Mat(side, side, CV_8UC3, cv::Scalar::all(0)));
  return d;
}

inline SynthOptions sim_options(const std::filesystem::path& bg, Variant v) {
  SynthOptions o;
  o.backgrounds = bg;
  o.scattering = "sim";
  o.reflective = "sim";
  o.variant = v;
  o.count = 8;
  o.seed = 11;
  o.progress = false;
  return o;
}

inline std::unique_ptr<SynthContext> open_context(const SynthOptions& o) {
  auto ctx = SynthContext::open(o);
  EXPECT_TRUE(ctx.has_value()) << (ctx ? "" : ctx.error().message);
  return ctx ? std::move(*ctx) : nullptr;
}

// Log-domain NCC of the scattering layer around two sources, each resampled to template scale.
inline double flare_similarity(const ComposedPair& p, const PairPlan& plan, size_t a, size_t b) {
  auto normalised = [&](size_t i) {
    const auto& s = plan.sources[i];
    const double f = 1.0 / s.scale;  // template px per image px
    const cv::Matx23d m(f, 0, 24 - f * s.at.x, 0, f, 24 - f * s.at.y);
    cv::Mat w, y;
    cv::warpAffine(p.scattering / s.intensity, w, m, cv::Size(48, 48), cv::INTER_AREA);
    cv::transform(w, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
    cv::log(y + 1e-4, y);
    cv::Mat smooth;  // the speckle and streaks, not the blob's overall shape (every sim flare is a round blob)
    cv::GaussianBlur(y, smooth, cv::Size(), 2.0);
    y -= smooth;
    cv::Scalar mean, sd;
    cv::meanStdDev(y, mean, sd);
    return cv::Mat((y - mean[0]) / sd[0]);
  };
  return cv::mean(normalised(a).mul(normalised(b)))[0];
}

// Both sources far enough inside the frame for their 48-template-px windows.
inline bool both_inside(const PairPlan& plan, size_t a, size_t b, int size = 512) {
  const auto in = [&](size_t i) {
    const double r = 24 * plan.sources[i].scale;
    return plan.sources[i].at.x > r && plan.sources[i].at.y > r && plan.sources[i].at.x < size - r &&
           plan.sources[i].at.y < size - r;
  };
  return in(a) && in(b);
}

}  // namespace flarerig::synth::synth_test
