// Fidelity of the scattering templates a catalogue gives (--only templates, #29): on sim pairs the sim knows
// the flare it added (the same world rendered noiseless through the flare lens and the clean lens, no
// motion), so each extraction is compared with that true layer: correlation, relative error of the halo
// (the layer blurred at 8 px) and of the streaks (what the blur leaves), and the residual scene structure
// (gradient energy of the error on the GT's edges over the GT's own gradient energy there), and the
// pixel error of the faint outer halo, where the frames' noise is most of the raw difference. Before: the
// old extraction, max(flare - GT, 0) unaligned; after: template_extraction.h with the pair's motion.
#include "bench/template_bench.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "daemon/synth/template_extraction.h"
#include "mocks/sim/sim_pair.h"

namespace flarerig::bench {
namespace {

cv::Mat lum(const cv::Mat& bgr) {
  cv::Mat y;
  cv::transform(bgr, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  return y;
}

cv::Mat to_float(const cv::Mat& mask) {
  cv::Mat f;
  mask.convertTo(f, CV_32F, 1 / 255.0);
  return f;
}

cv::Mat gradient_energy(const cv::Mat& y) {
  cv::Mat gx, gy;
  cv::Sobel(y, gx, CV_32F, 1, 0);
  cv::Sobel(y, gy, CV_32F, 0, 1);
  return gx.mul(gx) + gy.mul(gy);
}

struct Fidelity {
  double corr = 0, halo = 0, streaks = 0, scene = 0, faint = 0, edges = 0;
};

Fidelity measure(const cv::Mat& got_bgr, const cv::Mat& truth_bgr, const cv::Mat& gt_bgr, const cv::Mat& region,
                 const cv::Mat& structure) {
  const cv::Mat got = lum(got_bgr), truth = lum(truth_bgr);
  Fidelity f;
  cv::Scalar mg, sg, mt, st;
  cv::meanStdDev(got, mg, sg, region);
  cv::meanStdDev(truth, mt, st, region);
  f.corr = cv::mean(cv::Mat((got - mg[0]).mul(truth - mt[0])), region)[0] / (sg[0] * st[0]);
  cv::Mat got_halo, truth_halo;
  cv::GaussianBlur(got, got_halo, cv::Size(), 8, 8, cv::BORDER_REFLECT);
  cv::GaussianBlur(truth, truth_halo, cv::Size(), 8, 8, cv::BORDER_REFLECT);
  const cv::Mat r = to_float(region);
  auto rel = [&](const cv::Mat& a, const cv::Mat& b) {
    return std::sqrt(cv::sum(cv::Mat((a - b).mul(a - b)).mul(r))[0] / cv::sum(cv::Mat(b.mul(b)).mul(r))[0]);
  };
  f.halo = rel(got_halo, truth_halo);
  f.streaks = rel(cv::Mat(got - got_halo), cv::Mat(truth - truth_halo));
  // The faint outer halo (true layer 0.002..0.02), pixel by pixel: where the frames' noise is the error.
  cv::Mat faint;
  cv::Mat((truth < 0.02) & region).convertTo(faint, CV_32F, 1 / 255.0);
  f.faint = std::sqrt(cv::sum(cv::Mat((got - truth).mul(got - truth)).mul(faint))[0] /
                      cv::sum(cv::Mat(truth.mul(truth)).mul(faint))[0]);
  const cv::Mat s = to_float(structure);
  const double gt_edges = cv::sum(gradient_energy(lum(gt_bgr)).mul(s))[0];
  f.scene = cv::sum(gradient_energy(got - truth).mul(s))[0] / gt_edges;
  f.edges =
      cv::sum(gradient_energy(got).mul(s))[0] / gt_edges;  // the reading: the GT's edges left in the layer
  return f;
}

struct Case {
  const char* lens;
  double flux, brightness;
  const char* what;
};

}  // namespace

void template_bench(int seeds) {
  std::printf(
      "\n## Scattering templates from a catalogue: fidelity against the sim's true flare layer (--only templates)\n\n");
  std::printf(
      "sim pairs 768x512, 4 light sources, no ghosts, the flare frame moved by (0.31, -0.22) px and 0.008 deg (an "
      "accepted pair's motion);\n"
      "truth: the same world noiseless through the flare lens minus through the clean lens, unmoved. Region: true "
      "layer >= 0.002\n"
      "(the template's reach level) outside the clipped pixels of either frame (dilated 3 px); scene: the GT's edges "
      "(|grad|^2 > 1e-3)\n"
      "outside the clipped pixels. %d seed(s) per row, mean.\n\n",
      seeds);
  std::printf(
      "| lens | source flux | night | extraction | correlation | halo rel. err | streak rel. err | faint halo rel. err "
      "| scene residual | GT edges in layer | clipped px in flare frame |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  const Case cases[] = {{"oil", 2e4, 1.0, "single exposure, clipped sources"},
                        {"oil", 2e3, 1.0, "a short exposure (HDR stand-in)"},
                        {"dust", 2e3, 1.0, ""},
                        {"fingerprint", 2e3, 1.0, ""},
                        {"oil", 2e3, 0.25, "night, SNR < 5 background"}};
  for (const Case& c : cases) {
    Fidelity sum_before, sum_aligned, sum_after, sum_truth;
    double clipped = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      sim::SimPairSpec spec;
      spec.size = {768, 512};
      spec.seed = 41 + static_cast<std::uint64_t>(seed);
      spec.flare_lens = c.lens;
      spec.source_flux = c.flux;
      spec.brightness = c.brightness;
      spec.ghosts = false;
      spec.noise_scale = 0;
      const sim::SimPair clean = sim::render_pair(spec);
      const cv::Mat truth = clean.flare - clean.gt;
      spec.noise_scale = 1;
      spec.pose = {0.31, -0.22, 0.008};
      const sim::SimPair pair = sim::render_pair(spec);
      const synth::PairMotion motion{spec.pose.dx, spec.pose.dy, spec.pose.rotation_deg};
      const synth::ExtractedFlare after = synth::extract_added_flare(pair.gt, pair.flare, motion);
      const cv::Mat before = cv::max(pair.flare - pair.gt, 0.0);
      const cv::Mat aligned = cv::max(synth::align_flare_to_gt(pair.flare, motion) - pair.gt, 0.0);
      cv::Mat out = after.gt_clipped | after.flare_clipped;
      cv::dilate(out, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
      cv::Mat region = (lum(truth) >= 0.002) & ~out;
      cv::Mat structure = (gradient_energy(lum(clean.gt)) > 1e-3) & ~out;
      const Fidelity b = measure(before, truth, pair.gt, region, structure),
                     a = measure(after.added, truth, pair.gt, region, structure);
      const Fidelity m = measure(aligned, truth, pair.gt, region, structure),
                     t = measure(truth, truth, pair.gt, region, structure);
      for (auto [s, v] : {std::pair{&sum_before, b}, std::pair{&sum_aligned, m}, std::pair{&sum_after, a},
                          std::pair{&sum_truth, t}}) {
        s->corr += v.corr / seeds;
        s->halo += v.halo / seeds;
        s->streaks += v.streaks / seeds;
        s->scene += v.scene / seeds;
        s->faint += v.faint / seeds;
        s->edges += v.edges / seeds;
      }
      clipped += cv::countNonZero(after.flare_clipped) / static_cast<double>(seeds);
    }
    for (auto [name, f] :
         {std::pair{"truth (the sim's layer itself)", sum_truth}, std::pair{"before: max(flare - GT, 0)", sum_before},
          std::pair{"aligned only: max(aligned flare - GT, 0)", sum_aligned},
          std::pair{"after: aligned, noise-aware", sum_after}})
      std::printf("| %s | %.0e | %s | %s | %.3f | %.1f %% | %.1f %% | %.1f %% | %.2f %% | %.2f %% | %.0f%s%s |\n",
                  c.lens, c.flux, c.brightness < 1 ? "yes" : "no", name, f.corr, 100 * f.halo, 100 * f.streaks,
                  100 * f.faint, 100 * f.scene, 100 * f.edges, clipped, *c.what ? " — " : "", c.what);
    std::fflush(stdout);
  }
}

}  // namespace flarerig::bench
