// The static check at night (#26): a light-level sweep on two generators (the project's sim and the
// independent one of tests/support/, written apart from it), flarerig against OpenCV's phaseCorrelate
// (Hanning, raw luminance) and findTransformECC on the same pairs: error, sigma and its coverage, the
// Cramer-Rao bound, verdicts and time.
#include "bench/night_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "daemon/analysis/static_check.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/sim_pair.h"
#include "tests/support/independent_frames.h"

namespace flarerig::bench {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct Level {
  double light, read_noise;
};
// A normal night down to 1/16 of it, the read noise rising to 5x (the sweep).
const Level kLevels[] = {{1.0, 1.0}, {0.5, 1.5}, {0.25, 2.0}, {0.125, 3.0}, {0.0625, 5.0}};

struct Truth {
  double dx, dy;
};
enum class Kind { Still, NearLimit, Moved };
const char* kind_name(Kind k) { return k == Kind::Still ? "still" : k == Kind::NearLimit ? "near-limit" : "moved"; }

// Per pair: the frames (BGR linear), the truth and the oracle bound when the generator knows it.
struct Pair {
  cv::Mat gt, flare;
  Truth truth;
  double oracle_crb = 0;
  Kind kind;
};

Truth truth_for(Kind k, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> angle(0, 2 * std::numbers::pi), near(0.18, 0.32);
  const double a = angle(rng), m = k == Kind::Still ? 0.0 : k == Kind::Moved ? 0.5 : near(rng);
  return {m * std::cos(a), m * std::sin(a)};
}

Pair independent_pair(const Level& l, Kind k, std::uint64_t seed, std::mt19937_64& rng) {
  independent::NightPairSpec s;
  s.seed = seed;
  s.light_scale = l.light;
  s.read_noise_scale = l.read_noise;
  const Truth t = truth_for(k, rng);
  s.shift_x = t.dx;
  s.shift_y = t.dy;
  independent::NightPair p = independent::make_night_pair(s);
  Pair out;
  cv::cvtColor(p.gt, out.gt, cv::COLOR_RGB2BGR);
  cv::cvtColor(p.flare, out.flare, cv::COLOR_RGB2BGR);
  out.truth = t;
  out.oracle_crb = independent::oracle_crb_px(p);
  out.kind = k;
  return out;
}

Pair sim_pair(const Level& l, Kind k, std::uint64_t seed, std::mt19937_64& rng) {
  sim::SimPairSpec s;
  s.size = {1024, 683};
  s.seed = seed;
  s.brightness = 0.03 * l.light;  // 0.03: the sim's "night frame, SNR < 5 on the facades"
  s.noise_scale = 1.0;            // the sim's read noise is a sensor constant: light alone varies here
  const Truth t = truth_for(k, rng);
  s.pose = {t.dx, t.dy, 0};
  const sim::SimPair p = sim::render_pair(s);
  return {p.gt, p.flare, t, 0.0, k};
}

struct Estimate {
  double dx = 0, dy = 0;
  bool ok = false;
};

Estimate phase_correlate(const cv::Mat& gt, const cv::Mat& fl) {
  const cv::Mat a = to_luminance(gt), b = to_luminance(fl);
  cv::Mat window;
  cv::createHanningWindow(window, a.size(), CV_32F);
  const cv::Point2d s = cv::phaseCorrelate(a, b, window);
  return {s.x, s.y, true};
}

Estimate ecc(const cv::Mat& gt, const cv::Mat& fl) {
  const cv::Mat a = to_luminance(gt), b = to_luminance(fl);
  cv::Mat warp = cv::Mat::eye(2, 3, CV_32F);
  try {
    cv::findTransformECC(a, b, warp, cv::MOTION_TRANSLATION,
                         cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-6), cv::noArray(), 5);
  } catch (const cv::Exception&) {
    return {};
  }
  return {warp.at<float>(0, 2), warp.at<float>(1, 2), true};
}

struct Stats {
  int n = 0, failed = 0;
  double err2 = 0, ms = 0;
  void add(double e, double t) {
    ++n;
    err2 += e * e;
    ms += t;
  }
  double rms() const { return n ? std::sqrt(err2 / n) : NAN; }
  double mean_ms() const { return n + failed ? ms / (n + failed) : NAN; }
};

struct LevelRow {
  Stats flarerig, pc, ecc;
  double crb = 0, oracle = 0, sigma = 0;
  int axes = 0, in1 = 0, in2 = 0, finite = 0;
  int verdict[3][3] = {};  // [kind][static, undetermined, moved]
  int errors = 0;          // check_static refused the pair
};

int verdict_index(StaticVerdict v) { return v == StaticVerdict::Static ? 0 : v == StaticVerdict::Undetermined ? 1 : 2; }

void run_generator(const char* name, bool independent, int seeds, bool verbose) {
  std::printf(
      "\n#### Night light sweep, %s generator, 1024x683, %d seeds x (still, near-limit 0.18-0.32 px, moved 0.5 px) per "
      "level\n\n",
      name, seeds);
  std::printf(
      "| light | read noise | CRB px (frame) | CRB px (oracle) | flarerig RMS error px | flarerig mean sigma px | "
      "within 1 sigma | within 2 sigma "
      "| phaseCorrelate RMS px | ECC RMS px | flarerig ms | phaseCorrelate ms | ECC ms | still: static/undet./moved | "
      "near-limit | moved |\n"
      "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---|---|\n");
  std::mt19937_64 rng(independent ? 2626 : 2727);
  for (const Level& l : kLevels) {
    LevelRow row;
    for (int s = 0; s < seeds; ++s)
      for (Kind k : {Kind::Still, Kind::NearLimit, Kind::Moved}) {
        const std::uint64_t seed = 100 + static_cast<std::uint64_t>(s);
        const Pair p = independent ? independent_pair(l, k, seed, rng) : sim_pair(l, k, seed, rng);
        auto t0 = Clock::now();
        auto r = check_static(p.gt, p.flare);
        const double t_fr = ms_since(t0);
        if (!r) {
          ++row.errors;
          ++row.flarerig.failed;
          continue;
        }
        const double ex = r->dx - p.truth.dx, ey = r->dy - p.truth.dy;
        row.flarerig.add(std::hypot(ex, ey), t_fr);
        ++row.verdict[static_cast<int>(k)][verdict_index(r->motion_verdict)];
        if (std::isfinite(r->sigma_px)) {
          ++row.finite;
          row.sigma += r->sigma_px;
          row.crb += r->crb_px;
          for (double e : {ex, ey}) {
            ++row.axes;
            row.in1 += std::abs(e) <= r->sigma_px;
            row.in2 += std::abs(e) <= 2 * r->sigma_px;
          }
        }
        row.oracle += p.oracle_crb;
        if (verbose)
          std::fprintf(stderr,
                       "  %s light %.4g %s truth (%.3f, %.3f): (%.3f, %.3f) +- %.3f crb %.3f oracle %.3f %s %s\n", name,
                       l.light, kind_name(k), p.truth.dx, p.truth.dy, r->dx, r->dy, r->sigma_px, r->crb_px,
                       p.oracle_crb, to_string(r->motion_verdict), r->reason.c_str());
        t0 = Clock::now();
        const Estimate a = phase_correlate(p.gt, p.flare);
        const double t_pc = ms_since(t0);
        row.pc.add(std::hypot(a.dx - p.truth.dx, a.dy - p.truth.dy), t_pc);
        t0 = Clock::now();
        const Estimate b = ecc(p.gt, p.flare);
        const double t_ecc = ms_since(t0);
        if (b.ok)
          row.ecc.add(std::hypot(b.dx - p.truth.dx, b.dy - p.truth.dy), t_ecc);
        else {
          ++row.ecc.failed;
          row.ecc.ms += t_ecc;
        }
      }
    const int n = row.flarerig.n;
    auto verdicts = [&](Kind k) {
      const int* v = row.verdict[static_cast<int>(k)];
      return std::to_string(v[0]) + " / " + std::to_string(v[1]) + " / " + std::to_string(v[2]);
    };
    char oracle[32] = "-";
    if (independent) std::snprintf(oracle, sizeof oracle, "%.4f", row.oracle / (3.0 * seeds));
    char read_noise[16] = "sim's";  // the sim's read noise is its sensor's: light alone varies there
    if (independent) std::snprintf(read_noise, sizeof read_noise, "%gx", l.read_noise);
    std::printf(
        "| 1/%g | %s | %.4f | %s | %.4f | %.4f | %.0f %% | %.0f %% | %.4f | %.4f | %.0f | %.0f | %.0f | %s | %s | %s "
        "|\n",
        1.0 / l.light, read_noise, row.finite ? row.crb / row.finite : NAN, oracle, row.flarerig.rms(),
        row.finite ? row.sigma / row.finite : NAN, row.axes ? 100.0 * row.in1 / row.axes : NAN,
        row.axes ? 100.0 * row.in2 / row.axes : NAN, row.pc.rms(), row.ecc.rms(), row.flarerig.mean_ms(),
        row.pc.mean_ms(), row.ecc.mean_ms(), verdicts(Kind::Still).c_str(), verdicts(Kind::NearLimit).c_str(),
        verdicts(Kind::Moved).c_str());
    if (row.errors) std::printf("|  | %d pairs refused as bad input |\n", row.errors);
    (void)n;
  }
}

}  // namespace

void night_bench(int seeds) {
  const bool verbose = std::getenv("FLARERIG_BENCH_VERBOSE") != nullptr;
  std::printf("\n### The static check at night (#26)\n");
  std::printf(
      "CRB (frame): the bound the check reports (crb_px) from its own noise model and the noisy GT's gradient;\n"
      "CRB (oracle): the independent generator's, from the noiseless scene (DESIGN.md's formula, clipped pixels and\n"
      "60 px around each source left out). Coverage: axis errors within 1 and 2 reported sigma (finite sigma only).\n"
      "Verdicts: the camera-motion verdict (limit 0.25 px, k = 2).\n");
  run_generator("independent", true, seeds, verbose);
  run_generator("sim", false, seeds, verbose);
}

}  // namespace flarerig::bench
