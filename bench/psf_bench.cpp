#include "bench/bench_must.h"
#include "bench/psf_bench.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/psf_field.h"
#include "drivers/core/image_io.h"
#include "daemon/optics/renderer.h"

namespace flarerig::bench {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

}  // namespace

void psf_bench() {
  const cv::Size size(1024, 683);
  const int gx = 5, gy = 3, max_stops = 5;
  const auto lens = *optics::lens_preset("oil", 5);
  const optics::PsfSet psf = optics::make_psf_set(lens, {});
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("flarerig-psfbench-{}", ::getpid());
  std::filesystem::create_directories(dir);
  struct Pos {
    cv::Point2d at;
    std::vector<std::pair<std::filesystem::path, double>> files;
  };
  std::vector<Pos> field;
  for (int j = 0; j < gy; ++j)
    for (int i = 0; i < gx; ++i) {
      Pos p{{(i + 0.5) * size.width / gx + 0.3, (j + 0.5) * size.height / gy + 0.7}, {}};
      optics::SimWorld w;
      w.background = cv::Mat::zeros(size, CV_32FC3);
      w.sources.push_back({p.at.x, p.at.y, 1.0, cv::Vec3d(1e4, 1e4, 1e4)});
      w.lens = lens;
      const cv::Mat irr = to_luminance(optics::render_splat(w, psf, {}));
      for (int k = 0; k < max_stops; ++k) {
        const double t = 1e-5 * std::pow(10.0, k);
        cv::Mat v = cv::min(irr * t, 1.0), q, back;
        v.convertTo(q, CV_16U, 65535.0);
        q.convertTo(back, CV_32F, 1.0 / 65535.0);
        const auto f = dir / fmt::format("p{}{}-{}.png", j, i, k);
        must(write_png16(f, back), "write a bracket frame");
        p.files.push_back({f, t});
      }
      field.push_back(p);
    }
  // Decode once, keep in memory for the knob runs; time the decode on its own.
  std::vector<std::vector<BracketFrame>> brackets;
  auto t0 = Clock::now();
  for (const auto& p : field) {
    std::vector<BracketFrame> b;
    for (const auto& [f, t] : p.files) b.push_back({to_luminance(load_linear_image(f)->linear), t});
    brackets.push_back(b);
  }
  const double decode_ms = ms_since(t0);
  auto run = [&](int radius, int stops, double* ms) {
    std::vector<FieldPoint> pts;
    for (size_t i = 0; i < field.size(); ++i) {
      // The `stops` longest exposures: dropping the short ones loses the core first.
      std::vector<BracketFrame> b(brackets[i].end() - stops, brackets[i].end());
      pts.push_back({field[i].at, b, {}});
    }
    const auto t = Clock::now();
    auto r = analyze_psf_field(pts, size, radius);
    *ms = ms_since(t);
    std::vector<double> v;
    for (const auto& p : r->report["points"]) v.push_back(p.value("log_ncc", 0.0));
    return v;
  };
  double ref_ms = 0;
  const auto ref = run(100, max_stops, &ref_ms);
  std::printf("\n### PSF similarity analysis, 5x3 field, oil lens, 1024x683 (reference: radius 100 px, 5 stops)\n\n");
  std::printf(
      "| crop radius px | HDR stops | analysis ms (15 points) | mean |log-NCC - reference| |\n|---:|---:|---:|---:|\n");
  for (int radius : {30, 60, 100})
    for (int stops : {2, 3, 5}) {
      double ms = 0;
      const auto v = run(radius, stops, &ms);
      double err = 0;
      for (size_t i = 0; i < v.size(); ++i) err += std::abs(v[i] - ref[i]);
      std::printf("| %d | %d | %.0f | %.4f |\n", radius, stops, ms, err / static_cast<double>(v.size()));
    }
  std::printf(
      "\n| whole run (75 frames) | ms |\n|---|---:|\n| decode the frames only | %.0f |\n| analysis after decoding "
      "(radius 60, 5 stops) | ",
      decode_ms);
  double ms = 0;
  run(60, max_stops, &ms);
  std::printf("%.0f |\n| whole run (decode + analysis) / decode only | %.2f |\n", ms, (decode_ms + ms) / decode_ms);
  std::filesystem::remove_all(dir);
}

}  // namespace flarerig::bench
