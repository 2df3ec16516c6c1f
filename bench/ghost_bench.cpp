// Decentred sim frames (6 sources, default ghost specs, offsets up to 45 px): recall of the known ghosts,
// worst line distance, fitted-centre error, time; the 24 MP view is a 1 MP render upscaled 5.86x (the
// analysis time is what it measures; the scene's detail does not change it).
#include "bench/ghost_bench.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include <opencv2/imgproc.hpp>

#include "daemon/analysis/ghost_analysis.h"
#include "mocks/sim/multiview_ghosts.h"
#include "daemon/optics/pupil_psf.h"
#include "daemon/optics/renderer.h"
#include "daemon/optics/sensor.h"

namespace flarerig::bench {
namespace {

struct Frame {
  optics::SimWorld world;
  cv::Mat image, ghost_free;
};

Frame render(std::uint64_t seed, cv::Point2d decentre) {
  optics::SceneOptions so;
  so.seed = seed;
  so.light_sources = 6;
  so.source_flux = 6e4;
  Frame f;
  f.world = optics::make_night_scene(so);
  f.world.ghost_centre_offset = decentre;
  f.world.lens = *optics::lens_preset("clean", seed);
  const ExposureSettings es{400, 0.25, 8.0, 35.0, "daylight"};
  const optics::PsfSet psf = optics::make_psf_set(f.world.lens, {});
  f.image = optics::expose(optics::render_splat(f.world, psf, {}), es, {}, seed * 7 + 1);
  optics::SimWorld bare = f.world;
  bare.ghosts.clear();
  f.ghost_free = optics::expose(optics::render_splat(bare, psf, {}), es, {}, seed * 7 + 2);
  return f;
}

struct Tally {
  int known = 0, found = 0, frames = 0, centred = 0;
  double worst_line = 0, sum_line = 0, worst_centre = 0, ms = 0;
};

void score(const Frame& f, const GhostAnalysis& a, double scale, Tally& t) {
  ++t.frames;
  t.ms += a.elapsed_ms;
  if (a.fit.constraint != CentreConstraint::Point) return;
  ++t.centred;
  t.worst_centre = std::max(t.worst_centre, cv::norm(a.fit.centre * (1.0 / scale) - f.world.ghost_centre()));
  std::vector<int> detected_of(f.world.sources.size(), -1);
  for (size_t i = 0; i < f.world.sources.size(); ++i)
    for (size_t d = 0; d < a.sources.size(); ++d)
      if (std::hypot(a.sources[d].x_px / scale - f.world.sources[i].x,
                     a.sources[d].y_px / scale - f.world.sources[i].y) < 3)
        detected_of[i] = static_cast<int>(d);
  for (const auto& truth : sim::ghost_truth(f.world)) {
    if (!truth.visible || truth.radiance < 0.003) continue;
    ++t.known;
    for (const auto& g : a.fit.ghosts) {
      const auto& c = a.candidates[static_cast<size_t>(g.candidate)];
      if (std::hypot(c.x_px / scale - truth.at.x, c.y_px / scale - truth.at.y) > std::max(3.0, 0.3 * truth.radius_px))
        continue;
      if (g.source != detected_of[static_cast<size_t>(truth.source)]) continue;
      ++t.found;
      t.worst_line = std::max(t.worst_line, g.line_distance_px / scale);
      t.sum_line += g.line_distance_px / scale;
      break;
    }
  }
}

void print_row(const char* what, const Tally& t) {
  std::printf("| %s | %d | %d/%d = %.1f %% | %.2f | %.2f | %d/%d | %.2f | %.0f |\n", what, t.frames, t.found, t.known,
              t.known ? 100.0 * t.found / t.known : 0.0, t.found ? t.sum_line / t.found : 0.0, t.worst_line, t.centred,
              t.frames, t.worst_centre, t.frames ? t.ms / t.frames : 0.0);
}

}  // namespace

void ghost_bench(int frames, bool with_24mp) {
  std::printf(
      "\n### Ghost analysis on decentred sim frames (1024x683, 6 sources, 3 ghost specs; known = visible, >= 0.3 %% of "
      "white)\n\n");
  std::printf(
      "| input | frames | recall | mean line px | worst line px | centre fitted | worst centre error px | ms/frame "
      "|\n|---|---|---|---|---|---|---|---|\n");
  std::mt19937_64 rng(15);
  std::uniform_real_distribution<double> offset(-45, 45);
  Tally image, pair;
  Frame first;
  for (int i = 0; i < frames; ++i) {
    const Frame f = render(static_cast<std::uint64_t>(100 + i), {offset(rng), offset(rng)});
    if (auto a = analyze_ghosts_image(f.image)) score(f, *a, 1.0, image);
    if (auto a = analyze_ghosts_pair(f.ghost_free, f.image)) score(f, *a, 1.0, pair);
    if (i == 0) first = f;
  }
  print_row("whole frame", image);
  print_row("pair flare layer", pair);
  if (!with_24mp || first.image.empty()) return;
  const double scale = 6000.0 / first.image.cols;
  cv::Mat big, big_free;
  cv::resize(first.image, big, cv::Size(6000, 4000), 0, 0, cv::INTER_LINEAR);
  cv::resize(first.ghost_free, big_free, cv::Size(6000, 4000), 0, 0, cv::INTER_LINEAR);
  Tally big_image, big_pair;
  for (int rep = 0; rep < 3; ++rep) {
    if (auto a = analyze_ghosts_image(big)) score(first, *a, scale, big_image);
    if (auto a = analyze_ghosts_pair(big_free, big)) score(first, *a, scale, big_pair);
  }
  print_row("24 MP whole frame (x3 runs, errors in 1 MP px)", big_image);
  print_row("24 MP pair flare layer (x3 runs, errors in 1 MP px)", big_pair);
}

}  // namespace flarerig::bench
