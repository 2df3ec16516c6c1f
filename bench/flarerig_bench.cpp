// flarerig_bench: speed against error, printed as Markdown tables (bench/RESULTS.md records a run).
//   static check (three quality settings) vs OpenCV phaseCorrelate (Hanning) and findTransformECC,
//   on 512² sim pairs with moderate and heavy flare, and on a 24 MP pair;
//   sim rendering: splat vs the full-frame FFT reference (render_bench.cpp);
//   --only floor: where the lens-change error comes from; --only decode: the check on reduced decodes.
// Every pair has a known camera shift; error = |estimated - true| in pixels.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "bench/catalog_bench.h"
#include "bench/hard_case_bench.h"
#include "bench/night_bench.h"
#include "bench/static_floor_bench.h"
#include "bench/static_decode_bench.h"
#include "bench/pair_cache.h"
#include "bench/ghost_bench.h"
#include "bench/fusion_bench.h"
#include "bench/capture_loop_bench.h"
#include "bench/engine_session_bench.h"
#include "bench/psf_bench.h"
#include "bench/render_bench.h"
#include "bench/synth_bench.h"
#include "bench/template_bench.h"
#include "bench/shared_catalog_bench.h"
#include "daemon/analysis/static_check.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/sim_pair.h"

namespace {

using namespace flarerig;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct Estimate {
  double dx = 0, dy = 0;
  bool ok = false;
};
using Method = std::function<Estimate(const cv::Mat& gt, const cv::Mat& flare)>;

struct NamedMethod {
  std::string name;
  Method run;
};

Method ours(StaticCheckOptions o) {
  return [o](const cv::Mat& gt, const cv::Mat& fl) {
    auto r = check_static(gt, fl, o);
    return r ? Estimate{r->dx, r->dy, true} : Estimate{};
  };
}

// OpenCV baselines on the same linear luminance (log-compressed: on raw linear values the clipped
// sources dominate both of them completely).
cv::Mat baseline_input(const cv::Mat& img) {
  cv::Mat l = to_luminance(img), out;
  cv::log(l + 1e-3f, out);
  return out;
}

Estimate phase_correlate(const cv::Mat& gt, const cv::Mat& fl) {
  const cv::Mat a = baseline_input(gt), b = baseline_input(fl);
  cv::Mat window;
  cv::createHanningWindow(window, a.size(), CV_32F);
  const cv::Point2d s = cv::phaseCorrelate(a, b, window);
  return {s.x, s.y, true};
}

Estimate ecc(const cv::Mat& gt, const cv::Mat& fl) {
  const cv::Mat a = baseline_input(gt), b = baseline_input(fl);
  cv::Mat warp = cv::Mat::eye(2, 3, CV_32F);
  try {
    cv::findTransformECC(a, b, warp, cv::MOTION_EUCLIDEAN,
                         cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-6), cv::noArray(), 5);
  } catch (const cv::Exception&) {
    return {};
  }
  return {warp.at<float>(0, 2), warp.at<float>(1, 2), true};
}

struct Row {
  std::string method;
  double mean_err = 0, max_err = 0, mean_ms = 0;
  int failed = 0;
  int n = 0;
};

Row evaluate(const NamedMethod& m, const std::vector<sim::SimPair>& pairs, const std::vector<optics::Pose>& truth) {
  const bool verbose = std::getenv("FLARERIG_BENCH_VERBOSE") != nullptr;
  Row r;
  r.method = m.name;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const auto t0 = Clock::now();
    Estimate e = m.run(pairs[i].gt, pairs[i].flare);
    r.mean_ms += ms_since(t0);
    if (!e.ok) {
      ++r.failed;
      continue;
    }
    const double err = std::hypot(e.dx - truth[i].dx, e.dy - truth[i].dy);
    if (verbose) std::fprintf(stderr, "    pair %zu true (%.3f, %.3f) error %.4f\n", i, truth[i].dx, truth[i].dy, err);
    r.mean_err += err;
    r.max_err = std::max(r.max_err, err);
    ++r.n;
  }
  r.mean_ms /= static_cast<double>(pairs.size());
  if (r.n) r.mean_err /= r.n;
  return r;
}

void print_rows(const std::vector<Row>& rows) {
  // Time and error as ratios against the OpenCV baselines measured in the same run.
  double ecc_ms = 0, ecc_err = 0, pc_ms = 0, pc_err = 0;
  for (const auto& r : rows) {
    if (r.method.find("ECC") != std::string::npos) {
      ecc_ms = r.mean_ms;
      ecc_err = r.mean_err;
    }
    if (r.method.find("phaseCorrelate") != std::string::npos) {
      pc_ms = r.mean_ms;
      pc_err = r.mean_err;
    }
  }
  std::printf(
      "| method | mean error px | max error px | mean time ms | time / ECC | error / ECC | time / phaseCorr | error / "
      "phaseCorr | failed |\n"
      "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
  for (const auto& r : rows)
    std::printf("| %s | %.4f | %.4f | %.1f | %.3f | %.2f | %.2f | %.2f | %d |\n", r.method.c_str(), r.mean_err,
                r.max_err, r.mean_ms, ratio(r.mean_ms, ecc_ms), ratio(r.mean_err, ecc_err), ratio(r.mean_ms, pc_ms),
                ratio(r.mean_err, pc_err), r.failed);
  std::fflush(stdout);
}

std::vector<NamedMethod> methods(bool with_ecc) {
  StaticCheckOptions quick, fast, def, precise;
  quick.upsample = 20;
  quick.max_tiles = 9;
  quick.coarse_max_side = 256;
  quick.tile_size = 96;
  quick.detect_scene_change = false;
  fast.upsample = 20;
  fast.max_tiles = 4;
  fast.coarse_max_side = 512;
  fast.detect_scene_change = false;
  precise.upsample = 200;
  precise.max_tiles = 36;
  // The default before #13 part 2, session 6 (band-pass 1 / 4 px, 256 px tiles above 1024 px, level 1024),
  // so the curve shows what the session changed; and the default with 128 px tiles.
  StaticCheckOptions before, tiles128;
  before.smooth_sigma = 1.0;
  before.highpass_sigma = 4.0;
  before.coarse_max_side = 1024;
  tiles128.tile_size = 128;
  auto ours_before = [before](const cv::Mat& gt, const cv::Mat& fl) {
    StaticCheckOptions o = before;
    o.tile_size = std::max(gt.cols, gt.rows) > 1024 ? 256 : 128;
    return ours(o)(gt, fl);
  };

  std::vector<NamedMethod> m{
      {"flarerig static check, quick (up 20, 9 tiles of 96 px, level 256, no scene check)", ours(quick)},
      {"flarerig static check, fast (up 20, 4 tiles, level 512, no scene check)", ours(fast)},
      {"flarerig static check, default (up 100, 16 tiles of 128 px, 192 px above 1024 px frames)", ours(def)},
      {"flarerig static check, precise (up 200, 36 tiles)", ours(precise)},
      {"flarerig static check, default with 128 px tiles", ours(tiles128)},
      {"flarerig static check, the default's settings before this session (band 1 / 4 px, 256 px tiles above 1024 px, "
       "level 1024)",
       ours_before},
      {"OpenCV phaseCorrelate + Hanning, full frame", phase_correlate}};
  if (with_ecc) m.push_back({"OpenCV findTransformECC (Euclidean), full frame", ecc});
  return m;
}

// What the static section runs: which methods (name substring, empty = all).
struct StaticBenchOptions {
  std::string method_filter;
};
StaticBenchOptions g_static;

void bench_static(cv::Size size, const std::string& flare_lens, int n_pairs, bool with_ecc) {
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> sub(-0.6, 0.6);
  std::vector<sim::SimPair> pairs;
  std::vector<optics::Pose> truth;
  const auto t0 = Clock::now();
  for (int i = 0; i < n_pairs; ++i) {
    sim::SimPairSpec s;
    s.size = size;
    s.seed = 100 + static_cast<std::uint64_t>(i);
    s.flare_lens = flare_lens;
    s.pose = {sub(rng), sub(rng), 0};
    pairs.push_back(flarerig::bench::cached_pair(s));
    truth.push_back(s.pose);
  }
  std::fprintf(stderr, "  rendered %d %dx%d pairs in %.1f s\n", n_pairs, size.width, size.height, ms_since(t0) / 1000);
  std::printf("\n### Static check, %dx%d, clean GT -> %s lens, %d pairs, sub-pixel shifts in [-0.6, 0.6] px\n\n",
              size.width, size.height, flare_lens.c_str(), n_pairs);
  std::vector<Row> rows;
  for (const auto& m : methods(with_ecc)) {
    if (!g_static.method_filter.empty() && m.name.find(g_static.method_filter) == std::string::npos) continue;
    std::fprintf(stderr, "  %s\n", m.name.c_str());
    rows.push_back(evaluate(m, pairs, truth));
  }
  print_rows(rows);
}

// Which part of the error comes from noise, light-source halos, and the lens change (--only diagnose).
void diagnose() {
  {
    sim::SimPairSpec s;
    s.flare_lens = "clean";
    s.light_sources = 0;
    s.noise_scale = 0;
    auto p = sim::render_pair(s);
    std::printf(
        "\n### Fourier-shifted GT (exact shift): estimator alone\n\n| true dx | ours dx | ECC dx "
        "|\n|---:|---:|---:|\n");
    for (double dx : {0.1, 0.2, 0.3, 0.4, 0.7}) {
      cv::Mat b = optics::translate_band_limited(p.gt, dx, 0);
      auto r = check_static(p.gt, b);
      auto e = ecc(p.gt, b);
      std::printf("| %.2f | %.4f | %.4f |\n", dx, r ? r->dx : -99, e.dx);
    }
  }
  std::printf(
      "\n### Pixel locking: clean lens, no sources, no noise\n\n| true dx | ours dx | ours dy | ECC dx "
      "|\n|---:|---:|---:|---:|\n");
  for (double dx : {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0}) {
    sim::SimPairSpec s;
    s.flare_lens = "clean";
    s.light_sources = 0;
    s.noise_scale = 0;
    s.pose = {dx, 0, 0};
    auto p = sim::render_pair(s);
    auto r = check_static(p.gt, p.flare);
    auto e = ecc(p.gt, p.flare);
    if (dx == 0) {
      auto self = check_static(p.gt, p.gt);
      std::printf("| self | %.5f | %.5f | max|gt-flare| %.3g |\n", self->dx, self->dy,
                  cv::norm(p.gt, p.flare, cv::NORM_INF));
    }
    std::printf("| %.2f | %.4f | %.4f | %.4f |\n", dx, r ? r->dx : -99, r ? r->dy : -99, e.dx);
  }
  std::printf(
      "\n### Error budget of the default static check, 512x512, 6 pairs each\n\n| flare lens | sources | ghosts | "
      "noise | mean error px | max error px |\n|---|---:|---|---|---:|---:|\n");
  for (const char* lens : {"clean", "oil", "heavy"})
    for (int sources : {0, 4})
      for (bool ghosts : {false, true})
        for (double noise : {0.0, 1.0}) {
          if (sources == 0 && ghosts) continue;
          std::mt19937_64 rng(99);
          std::uniform_real_distribution<double> sub(-0.6, 0.6);
          double sum = 0, mx = 0;
          for (int i = 0; i < 6; ++i) {
            sim::SimPairSpec s;
            s.seed = 200 + static_cast<std::uint64_t>(i);
            s.flare_lens = lens;
            s.light_sources = sources;
            s.noise_scale = noise;
            s.ghosts = ghosts;
            s.pose = {sub(rng), sub(rng), 0};
            auto p = sim::render_pair(s);
            auto r = check_static(p.gt, p.flare);
            const double e = r ? std::hypot(r->dx - s.pose.dx, r->dy - s.pose.dy) : 99;
            sum += e;
            mx = std::max(mx, e);
          }
          std::printf("| %s | %d | %s | %s | %.4f | %.4f |\n", lens, sources, ghosts ? "yes" : "no",
                      noise > 0 ? "yes" : "no", sum / 6, mx);
          std::fflush(stdout);
        }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"flarerig_bench: speed against error of the static check and the sim renderer (Markdown tables)"};
  int pairs = 12;
  bool quick = false, skip_24mp = false;
  std::string only;
  app.add_option("--pairs", pairs, "Sim pairs per 512² condition")->check(CLI::Range(1, 200));
  app.add_flag("--quick", quick, "Few pairs, no 24 MP frame, small render sizes (a smoke run)");
  app.add_flag("--no-24mp", skip_24mp, "Skip the 24 MP static-check run");
  bool large_only = false;
  app.add_flag("--large-only", large_only, "Static section: only the 1 MP and 24 MP frames");
  std::vector<std::string> static_sizes;
  app.add_option("--static-size", static_sizes,
                 "Static section: only these frame sizes, WxH (e.g. 6000x4000), clean GT -> oil");
  int static_pairs = 0;
  app.add_option("--static-pairs", static_pairs, "Pairs per --static-size frame (default: 4 up to 1 MP, 2 above)")
      ->check(CLI::Range(1, 200));
  app.add_option("--methods", g_static.method_filter,
                 "Static section: only the methods whose name contains this (e.g. \"default\")");
  app.add_option("--pair-cache", flarerig::bench::pair_cache_dir(),
                 "Keep rendered static-section pairs in this directory (float TIFF) and reuse them");
  app.add_option("--only", only,
                 "Run one section: static | night | render | diagnose | floor | decode | hard | catalog | psf | "
                 "capture | session | ghosts | fusion | synth | templates | shared-catalog")
      ->check(CLI::IsMember({"static", "night", "render", "diagnose", "floor", "decode", "catalog", "psf", "capture",
                             "hard", "session", "ghosts", "fusion", "synth", "templates", "shared-catalog"}));
  int rows = 1000000, hard_shifts = 50;
  int night_seeds = 4;
  app.add_option("--night-seeds", night_seeds,
                 "Scenes per light level, each still, near the limit and moved (--only night)")
      ->check(CLI::Range(1, 100));
  app.add_option("--hard-shifts", hard_shifts, "Random shifts per hard case (--only hard)")->check(CLI::Range(1, 1000));
  std::string hard_case;
  app.add_option("--hard-case", hard_case,
                 "Only the hard cases whose name contains this (--only hard), e.g. \"heavy flare\"");
  app.add_option("--rows", rows, "Flare captures in the synthetic catalogue (--only catalog)")
      ->check(CLI::Range(1000, 10000000));
  int shared_rows = 100000;
  app.add_option("--shared-rows", shared_rows,
                 "Flare captures in the rig catalogue synced to PostgreSQL (--only shared-catalog)")
      ->check(CLI::Range(1000, 10000000));
  std::string ghost_dump;
  app.add_option(
      "--ghost-dump", ghost_dump,
      "--only ghosts: write every whole-frame case (GT, flare, overlay, analysis JSON with the truth) to DIR");
  bool ghost_plain_layer = false;
  app.add_flag("--ghost-plain-layer", ghost_plain_layer,
               "--only ghosts: search pairs on flare - GT as it is, not in units of its noise (the baseline)");
  int threads = 0;
  app.add_option("--threads", threads, "OpenCV threads (default: one per CPU)")->check(CLI::Range(1, 256));
  CLI11_PARSE(app, argc, argv);
  if (quick) {
    pairs = std::min(pairs, 3);
    skip_24mp = true;
  }
  cv::setNumThreads(threads > 0 ? threads : cv::getNumberOfCPUs());
  std::printf("## flarerig bench (%d OpenCV threads)\n", cv::getNumThreads());
  for (const auto& text : static_sizes) {
    int w = 0, h = 0;
    if (std::sscanf(text.c_str(), "%dx%d", &w, &h) != 2 || w < 64 || h < 64) {
      std::fprintf(stderr, "--static-size: expected WxH with both sides >= 64, got \"%s\"\n", text.c_str());
      return 2;
    }
    bench_static({w, h}, "oil", static_pairs > 0 ? static_pairs : (w * h > 1100000 ? 2 : 4), true);
  }
  if (!static_sizes.empty()) return 0;
  if (only.empty() || only == "static") {
    if (!large_only) {
      bench_static({512, 512}, "clean", pairs, true);
      bench_static({512, 512}, "oil", pairs, true);
      bench_static({512, 512}, "heavy", pairs, true);
    }
    bench_static({1024, 1024}, "oil", std::max(2, pairs / 3), true);
    if (!skip_24mp) bench_static({6000, 4000}, "oil", 2, true);
  }
  if (only == "diagnose") diagnose();
  if (only == "floor") flarerig::bench::static_floor_bench();
  if (only == "decode") flarerig::bench::static_decode_bench(2);
  if (only.empty() || only == "night") flarerig::bench::night_bench(quick ? 1 : night_seeds);
  if (only.empty() || only == "hard") flarerig::bench::hard_case_bench(quick ? 6 : hard_shifts, hard_case);
  if (only.empty() || only == "psf") flarerig::bench::psf_bench();
  if (only.empty() || only == "ghosts") {
    flarerig::bench::ghost_bench(quick ? 3 : 12, !quick && !skip_24mp);
    flarerig::bench::ghost_scene_bench(quick ? 1 : 3, ghost_dump, ghost_plain_layer);
    flarerig::bench::ghost_flow_bench();
  }
  if (only.empty() || only == "fusion") flarerig::bench::fusion_bench(quick ? 1 : 3, !quick && !skip_24mp);
  if (only.empty() || only == "capture") flarerig::bench::capture_loop_bench(quick);
  if (only.empty() || only == "session") flarerig::bench::engine_session_bench(quick);
  if (only.empty() || only == "catalog") flarerig::bench::catalog_bench(quick ? 20000 : rows);
  if (only.empty() || only == "synth") flarerig::bench::synth_bench(quick);
  if (only.empty() || only == "templates") flarerig::bench::template_bench(quick ? 1 : 2);
  if (only.empty() || only == "shared-catalog") flarerig::bench::shared_catalog_bench(quick ? 20000 : shared_rows);
  if (only.empty() || only == "render")
    flarerig::bench::render_bench(quick ? std::vector<cv::Size>{{1224, 816}}
                                        : std::vector<cv::Size>{{1224, 816}, {3000, 2000}, {6000, 4000}});
  return 0;
}
