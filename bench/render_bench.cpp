// Splat vs the full-frame FFT reference (render_bench.h). Both renderers get the same world and PSF in
// the same run; times are the best of a few runs (the first run of each pays the page faults of its
// frame-sized buffers).
#include "bench/render_bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>

#include "daemon/optics/renderer.h"

namespace flarerig::bench {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double rel_l1(const cv::Mat& a, const cv::Mat& ref) {
  return cv::norm(a, ref, cv::NORM_L1) / cv::norm(ref, cv::NORM_L1);
}

template <typename F>
double best_ms(int runs, cv::Mat& out, F render) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < runs; ++i) {
    const auto t0 = Clock::now();
    out = render();
    best = std::min(best, ms_since(t0));
  }
  return best;
}

struct PsfCase {
  const char* name;
  const char* lens;
  int grid;
};

}  // namespace

void render_bench(const std::vector<cv::Size>& sizes) {
  const PsfCase psfs[] = {{"narrow (oil, 256 px support)", "oil", 256}, {"wide (heavy, 512 px support)", "heavy", 512}};
  const int source_counts[] = {6, 50};
  std::printf("\n### Sim rendering: splat vs full-frame FFT reference (%d OpenCV threads)\n\n", cv::getNumThreads());
  std::printf(
      "| frame | PSF | sources | splat ms | FFT ms | FFT / splat | relative L1 "
      "|\n|---|---|---:|---:|---:|---:|---:|\n");
  for (const cv::Size size : sizes) {
    // One world per size; the 6-source world is the first 6 of the 50 (make_night_scene draws the
    // sources after the background, so it is the world make_night_scene would give for 6).
    optics::SceneOptions so;
    so.size = size;
    so.seed = 5;
    so.light_sources = 50;
    std::fprintf(stderr, "  render: %dx%d scene\n", size.width, size.height);
    const optics::SimWorld world50 = optics::make_night_scene(so);
    for (const PsfCase& pc : psfs) {
      optics::PupilGrid grid;
      grid.size = pc.grid;
      optics::SimWorld world = world50;
      world.lens = *optics::lens_preset(pc.lens, 5);
      const optics::PsfSet psf = optics::make_psf_set(world.lens, grid);
      for (const int n : source_counts) {
        world.sources.assign(world50.sources.begin(), world50.sources.begin() + n);
        cv::Mat ref, fast;
        const double ref_ms = best_ms(2, ref, [&] { return optics::render_reference(world, psf, {}); });
        const double fast_ms = best_ms(3, fast, [&] { return optics::render_splat(world, psf, {}); });
        std::printf("| %dx%d | %s | %d | %.0f | %.0f | %.1f | %.2e |\n", size.width, size.height, pc.name, n, fast_ms,
                    ref_ms, ref_ms / fast_ms, rel_l1(fast, ref));
        std::fflush(stdout);
      }
    }
  }
}

}  // namespace flarerig::bench
