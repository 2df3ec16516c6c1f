// Per hard case: static / moved / undetermined against the truth, bias, sigma calibration; then k vs error rates.
#include "bench/hard_case_bench.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <vector>

#include "daemon/analysis/static_check.h"
#include "mocks/sim/hard_cases.h"

namespace flarerig::bench {
namespace {

struct Sample {
  bool ok = false, truly_moved = false;
  double shift = 0, sigma = 0, rotation = 0, sigma_rotation = 0;
  double ex = 0, ey = 0;  // estimate - truth
  StaticVerdict verdict = StaticVerdict::Undetermined;
  bool scene_change = false;
};

// The motion verdict recomputed for another k (the same rule as the check: interval against the limit).
StaticVerdict verdict_at(const Sample& s, double k, const StaticCheckOptions& o) {
  auto side = [k](double v, double sigma, double limit) {
    return v + k * sigma < limit ? 0 : v - k * sigma > limit ? 2 : 1;
  };
  const int a = side(s.shift, s.sigma, o.max_shift_px),
            b = side(std::abs(s.rotation), s.sigma_rotation, o.max_rotation_deg);
  const int worst = (a == 2 || b == 2) ? 2 : std::max(a, b);
  return worst == 0 ? StaticVerdict::Static : worst == 2 ? StaticVerdict::Moved : StaticVerdict::Undetermined;
}

struct Rates {
  int stat = 0, moved = 0, fa = 0, fr = 0, und_s = 0, und_m = 0;
};

Rates rates(const std::vector<Sample>& v, double k, const StaticCheckOptions& o) {
  Rates r;
  for (const auto& s : v) {
    if (!s.ok) continue;
    const StaticVerdict d = verdict_at(s, k, o);
    if (s.truly_moved) {
      ++r.moved;
      r.fa += d == StaticVerdict::Static;
      r.und_m += d == StaticVerdict::Undetermined;
    } else {
      ++r.stat;
      r.fr += d == StaticVerdict::Moved;
      r.und_s += d == StaticVerdict::Undetermined;
    }
  }
  return r;
}

// The same sample as if the check had used another sigma floor (the floor is added in quadrature).
Sample with_floor(Sample s, double used_floor, double floor) {
  if (std::isfinite(s.sigma))
    s.sigma = std::sqrt(std::max(0.0, s.sigma * s.sigma - used_floor * used_floor) + floor * floor);
  return s;
}

}  // namespace

void hard_case_bench(int shifts, const std::string& only_case) {
  const StaticCheckOptions o;
  const bool verbose = std::getenv("FLARERIG_BENCH_VERBOSE") != nullptr;  // one line per pair on stderr
  std::printf(
      "\n### Hard cases, 512x512, %d random shifts each, |t| uniform in [0.1, 0.4] px (limit %.2f px), k = %.1f\n\n",
      shifts, o.max_shift_px, o.k_sigma);
  std::printf(
      "| case | truly static: static / undet. / moved | truly moved: moved / undet. / static | false accept | false "
      "reject "
      "| bias dx, dy px | mean error px | median error px | mean sigma px | errors within 2 sigma | no measurement | "
      "failed |\n"
      "|---|---|---|---:|---:|---|---:|---:|---:|---:|---:|---:|\n");
  std::vector<std::vector<Sample>> all;
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> mag(0.1, 0.4), angle(0, 2 * std::numbers::pi);
  for (const auto c : sim::all_hard_cases()) {
    if (!only_case.empty() && sim::hard_case_name(c).find(only_case) == std::string::npos) continue;
    std::vector<Sample> v;
    for (int i = 0; i < shifts; ++i) {
      const double m = mag(rng), a = angle(rng);
      const auto hp = sim::hard_case_pair(c, m * std::cos(a), m * std::sin(a), 500 + static_cast<std::uint64_t>(i));
      const auto pair = sim::render_pair(hp.spec);
      Sample s;
      s.truly_moved =
          std::hypot(hp.true_dx, hp.true_dy) > o.max_shift_px || std::abs(hp.true_rotation_deg) > o.max_rotation_deg;
      auto r = check_static(pair.gt, pair.flare, o);
      if (r) {
        s.ok = true;
        s.shift = std::hypot(r->dx, r->dy);
        s.sigma = r->sigma_px;
        s.rotation = r->rotation_deg;
        s.sigma_rotation = r->sigma_rotation_deg;
        s.ex = r->dx - hp.true_dx;
        s.ey = r->dy - hp.true_dy;
        s.verdict = r->motion_verdict;
        s.scene_change = r->scene_change;
      }
      if (verbose) {
        if (r)
          std::fprintf(stderr, "  %s #%d true (%+.3f, %+.3f) est (%+.3f, %+.3f) sigma %.4f tiles %d/%zu %s\n",
                       sim::hard_case_name(c).c_str(), i, hp.true_dx, hp.true_dy, r->dx, r->dy, r->sigma_px,
                       r->tiles_used, r->tiles.size(), to_string(r->motion_verdict));
        else
          std::fprintf(stderr, "  %s #%d true (%+.3f, %+.3f) error: %s\n", sim::hard_case_name(c).c_str(), i,
                       hp.true_dx, hp.true_dy, r.error().message.c_str());
      }
      v.push_back(s);
    }
    // Verdicts over every pair the check answered; bias, error and calibration over the pairs it measured
    // (finite sigma): a pair with no measurement (sigma infinite) is counted apart.
    int fail = 0, within = 0, n = 0, scene = 0, unmeasured = 0;
    double bx = 0, by = 0, err = 0, sig = 0;
    std::vector<double> errors;
    int ss = 0, su = 0, sm = 0, mm = 0, mu = 0, ms = 0;
    for (const auto& s : v) {
      if (!s.ok) {
        ++fail;
        continue;
      }
      if (s.truly_moved) {
        mm += s.verdict == StaticVerdict::Moved;
        mu += s.verdict == StaticVerdict::Undetermined;
        ms += s.verdict == StaticVerdict::Static;
      } else {
        ss += s.verdict == StaticVerdict::Static;
        su += s.verdict == StaticVerdict::Undetermined;
        sm += s.verdict == StaticVerdict::Moved;
      }
      scene += s.scene_change;
      if (!std::isfinite(s.sigma)) {
        ++unmeasured;
        continue;
      }
      ++n;
      bx += s.ex;
      by += s.ey;
      err += std::hypot(s.ex, s.ey);
      sig += s.sigma;
      errors.push_back(std::hypot(s.ex, s.ey));
      within += (std::abs(s.ex) <= 2 * s.sigma) + (std::abs(s.ey) <= 2 * s.sigma);
    }
    std::sort(errors.begin(), errors.end());
    const double median = errors.empty() ? 0 : errors[errors.size() / 2];
    const int ns = ss + su + sm, nm = mm + mu + ms;
    std::printf(
        "| %s | %d / %d / %d | %d / %d / %d | %.1f %% | %.1f %% | %+.4f, %+.4f | %.4f | %.4f | %.4f | %.1f %% | %d | "
        "%d |\n",
        sim::hard_case_name(c).c_str(), ss, su, sm, mm, mu, ms, nm ? 100.0 * ms / nm : 0.0, ns ? 100.0 * sm / ns : 0.0,
        n ? bx / n : 0, n ? by / n : 0, n ? err / n : 0, median, n ? sig / n : 0, n ? 50.0 * within / n : 0, unmeasured,
        fail);
    if (c == sim::HardCase::MovingObject)
      std::fprintf(stderr, "  moving object: scene change flagged in %d of %d\n", scene, n);
    std::fflush(stdout);
    all.push_back(std::move(v));
  }
  std::printf(
      "\n### The choice of k: false accept / false reject / undetermined over all hard cases above\n\n"
      "| k | false accept (moved called static) | false reject (static called moved) | undetermined "
      "|\n|---:|---:|---:|---:|\n");
  for (double k : {1.0, 1.5, 2.0, 2.5, 3.0}) {
    Rates t;
    for (const auto& v : all) {
      const Rates r = rates(v, k, o);
      t.stat += r.stat;
      t.moved += r.moved;
      t.fa += r.fa;
      t.fr += r.fr;
      t.und_s += r.und_s;
      t.und_m += r.und_m;
    }
    std::printf("| %.1f | %.1f %% (%d of %d) | %.1f %% (%d of %d) | %.1f %% |\n", k,
                100.0 * t.fa / std::max(1, t.moved), t.fa, t.moved, 100.0 * t.fr / std::max(1, t.stat), t.fr, t.stat,
                100.0 * (t.und_s + t.und_m) / std::max(1, t.stat + t.moved));
  }
  std::printf(
      "\n### The sigma floor: calibration and error rates at k = %.1f over the same measured pairs (floor in "
      "quadrature)\n\n"
      "| sigma floor px | errors within 2 sigma, all cases | worst case | false accept | false reject | undetermined "
      "|\n"
      "|---:|---:|---:|---:|---:|---:|\n",
      o.k_sigma);
  for (double floor : {0.01, 0.0125, 0.015, 0.0175, 0.02}) {
    int within = 0, axes = 0;
    double worst = 100;
    Rates t;
    for (const auto& v : all) {
      std::vector<Sample> w;
      int in_case = 0, n_case = 0;
      for (const auto& s0 : v) {
        if (!s0.ok || !std::isfinite(s0.sigma)) continue;
        const Sample s = with_floor(s0, o.sigma_floor_px, floor);
        in_case += (std::abs(s.ex) <= 2 * s.sigma) + (std::abs(s.ey) <= 2 * s.sigma);
        n_case += 2;
        w.push_back(s);
      }
      within += in_case;
      axes += n_case;
      if (n_case) worst = std::min(worst, 100.0 * in_case / n_case);
      const Rates r = rates(w, o.k_sigma, o);
      t.stat += r.stat;
      t.moved += r.moved;
      t.fa += r.fa;
      t.fr += r.fr;
      t.und_s += r.und_s;
      t.und_m += r.und_m;
    }
    std::printf("| %.4f%s | %.1f %% | %.1f %% | %.1f %% (%d of %d) | %.1f %% (%d of %d) | %.1f %% |\n", floor,
                std::abs(floor - o.sigma_floor_px) < 1e-9 ? " (default)" : "", 100.0 * within / std::max(1, axes),
                worst, 100.0 * t.fa / std::max(1, t.moved), t.fa, t.moved, 100.0 * t.fr / std::max(1, t.stat), t.fr,
                t.stat, 100.0 * (t.und_s + t.und_m) / std::max(1, t.stat + t.moved));
  }
  std::fflush(stdout);
}

}  // namespace flarerig::bench
