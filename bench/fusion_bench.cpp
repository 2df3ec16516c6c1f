// Rows: V x estimator on the same seeds; every number from mocks/sim/multiview_sequence.h's score.
#include "bench/fusion_bench.h"

#include <chrono>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "daemon/analysis/multiview_fusion.h"
#include "mocks/sim/multiview_sequence.h"

namespace flarerig::bench {
namespace {

struct Tally {
  int runs = 0, failed = 0;
  double ms = 0, ghost_before = 0, ghost_after = 0, residual = 0, worst_residual = 0, outside_before = 0,
         outside_after = 0, outside_vs_ref = 0, worst_outside_drop = -1e9, unsupported = 0;
};

std::vector<FusionView> views_of(const sim::SimSequence& s) {
  std::vector<FusionView> out;
  for (size_t i = 0; i < s.views.size(); ++i) out.push_back({"view " + std::to_string(i), s.views[i], s.settings});
  return out;
}

void add(Tally& t, const sim::SimSequence& s, const MultiviewFusionOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  auto f = fuse_views(views_of(s), s.reference, o);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!f) {
    ++t.failed;
    std::fprintf(stderr, "fusion failed: %s\n", f.error().describe().c_str());
    return;
  }
  const sim::FusionScore sc = sim::score_fusion(s, f->fused);
  ++t.runs;
  t.ms += ms;
  t.ghost_before += sc.psnr_ghost_before;
  t.ghost_after += sc.psnr_ghost_after;
  t.residual += sc.residual_ghost_energy;
  t.worst_residual = std::max(t.worst_residual, std::abs(sc.residual_ghost_energy));
  t.outside_before += sc.psnr_outside_before;
  t.outside_after += sc.psnr_outside_after;
  t.outside_vs_ref += sc.psnr_outside_vs_reference;
  t.worst_outside_drop = std::max(t.worst_outside_drop, sc.psnr_outside_before - sc.psnr_outside_after);
  t.unsupported += 100.0 * static_cast<double>(f->unsupported_pixels) / static_cast<double>(f->support.total());
}

void print_row(const char* what, int views, const char* estimator, const Tally& t) {
  const double n = std::max(1, t.runs);
  std::printf("| %s | %d | %s | %d%s | %.0f | %.1f | %.1f | %+.3f (worst %.3f) | %.2f | %.2f | %.2f | %.2f | %.3f |\n",
              what, views, estimator, t.runs, t.failed ? " (+failed)" : "", t.ms / n, t.ghost_before / n,
              t.ghost_after / n, t.residual / n, t.worst_residual, t.outside_before / n, t.outside_after / n,
              t.worst_outside_drop, t.outside_vs_ref / n, t.unsupported / n);
}

sim::SequenceSpec spec_for(int views, std::uint64_t seed) {
  sim::SequenceSpec s;
  s.views = views;
  s.seed = seed;
  return s;
}

}  // namespace

void fusion_bench(int sequences, bool with_large) {
  std::printf(
      "\n### Ghost-free GT by multi-view fusion (1024x683 sim sequences, 6 sources, 3 ghost specs, decentred centre, "
      "45 px slider step)\n\n");
  std::printf(
      "PSNR in dB against the noise-free ghost-free truth of the reference (peak 1.0); \"ghost\" = the reference's "
      "true ghost discs,\n"
      "\"outside\" = the rest minus a 10 px band around them and an 8 px frame edge; residual = luminance excess left "
      "/ excess before.\n\n");
  std::printf(
      "| frames | V | estimator | sequences | ms/sequence | PSNR ghost before | PSNR ghost after | residual ghost "
      "energy | PSNR outside before | "
      "PSNR outside after | worst outside drop dB | outside fused vs reference | unsupported %% |\n");
  std::printf("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int views : {3, 5, 9}) {
    std::vector<sim::SimSequence> seqs;
    for (int i = 0; i < sequences; ++i)
      seqs.push_back(sim::render_sequence(spec_for(views, static_cast<std::uint64_t>(200 + i))));
    for (FusionEstimator e : {FusionEstimator::Median, FusionEstimator::TrimmedMean}) {
      MultiviewFusionOptions o;
      o.estimator = e;
      Tally t;
      for (const auto& s : seqs) add(t, s, o);
      print_row("1024x683", views, to_string(e), t);
    }
    if (views == 5) {  // the masks' share: the same views without the model's masks
      MultiviewFusionOptions o;
      o.lens = GhostLensModel{};
      Tally t;
      for (const auto& s : seqs) add(t, s, o);
      print_row("1024x683, no ghost masks", views, "median", t);
    }
  }
  {
    // Near facades (slider_scene.h: 6 m, 40 mm steps = 6.6 px of parallax per view against the skyline
    // at 300 m, on top of the 45 px pose): one homography per view against a homography per layer.
    std::vector<sim::SimSequence> seqs;
    for (int i = 0; i < sequences; ++i) {
      sim::SequenceSpec spec = spec_for(5, static_cast<std::uint64_t>(200 + i));
      spec.slider_step_mm = 40;
      spec.light_sources = 12;  // the slider scene keeps only the skyline's lamps between the facades
      seqs.push_back(sim::render_sequence(spec));
    }
    for (int layers : {1, ViewRegistrationOptions::kAutoLayers}) {
      MultiviewFusionOptions o;
      o.registration.max_layers = layers;
      Tally t;
      for (const auto& s : seqs) add(t, s, o);
      print_row(layers == 1 ? "1024x683 near facades, one homography" : "1024x683 near facades, --layers auto", 5,
                "median", t);
    }
  }
  if (!with_large) return;
  // 24 MP: the first V = 5 sequence upscaled (the registration, masks and stack see 24 MP; the content is 1 MP's).
  sim::SimSequence s = sim::render_sequence(spec_for(5, 200));
  const cv::Size big(6000, 4000);
  for (auto& v : s.views) cv::resize(v, v, big, 0, 0, cv::INTER_LINEAR);
  cv::resize(s.truth, s.truth, big, 0, 0, cv::INTER_LINEAR);
  cv::resize(s.ghost_region, s.ghost_region, big, 0, 0, cv::INTER_NEAREST);
  cv::resize(s.scored_region, s.scored_region, big, 0, 0, cv::INTER_NEAREST);
  Tally t;
  add(t, s, {});
  print_row("6000x4000 (1 MP sequence upscaled)", 5, "median", t);
}

}  // namespace flarerig::bench
