// `flarerig psf simulate` (bracketed point-source frames from the sim, for trying the analysis) and
// `flarerig psf analyze` (the similarity of the PSF across the field, from frames captured anywhere).
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli/commands.h"
#include "daemon/analysis/psf_field.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/renderer.h"

namespace flarerig::cli {
namespace {

struct SimArgs {
  std::string out, lens = "oil", grid = "5x3", size = "1024x683";
  int stops = 4;
  std::uint64_t seed = 5;
};

int run_simulate(const SimArgs& a) {
  int gx = 0, gy = 0, w = 0, h = 0;
  if (std::sscanf(a.grid.c_str(), "%dx%d", &gx, &gy) != 2 || gx < 1 || gy < 1) return report_error({ErrorCode::BadInput, "--grid wants NxM", false});
  if (std::sscanf(a.size.c_str(), "%dx%d", &w, &h) != 2 || w < 128 || h < 128) return report_error({ErrorCode::BadInput, "--size wants WxH", false});
  auto lens = sim::lens_preset(a.lens, a.seed);
  if (!lens) return report_error(lens.error());
  std::filesystem::create_directories(a.out);
  const sim::PsfSet psf = sim::make_psf_set(*lens, {});
  std::ofstream csv(std::filesystem::path(a.out) / "positions.csv");
  csv << "file,exposure_s,x_px,y_px\n";
  for (int j = 0; j < gy; ++j)
    for (int i = 0; i < gx; ++i) {
      const double x = (i + 0.5) * w / gx + 0.3, y = (j + 0.5) * h / gy + 0.7;
      sim::SimWorld world;
      world.background = cv::Mat::zeros(h, w, CV_32FC3);
      world.sources.push_back({x, y, 1.0, cv::Vec3d(1e4, 1e4, 1e4)});
      world.lens = *lens;
      const cv::Mat irr = to_luminance(sim::render_splat(world, psf, {}));
      for (int k = 0; k < a.stops; ++k) {
        const double t = 1e-4 * std::pow(10.0, k);
        cv::Mat v = cv::min(irr * t, 1.0), q, back, bgr;
        v.convertTo(q, CV_16U, 65535.0);
        q.convertTo(back, CV_32F, 1.0 / 65535.0);
        cv::cvtColor(back, bgr, cv::COLOR_GRAY2BGR);
        const std::string name = fmt::format("p{:02d}{:02d}-e{}.png", j, i, k);
        if (auto s = write_png16(std::filesystem::path(a.out) / name, bgr); !s) return report_error(s.error());
        csv << fmt::format("{},{:g},{:.3f},{:.3f}\n", name, t, x, y);
      }
    }
  std::printf("wrote %d positions x %d exposures to %s (positions.csv)\n", gx * gy, a.stops, a.out.c_str());
  return 0;
}

struct AnalyzeArgs {
  std::string frames, positions, out;
  int max_radius = 60;
  bool json = false;
};

int run_analyze(const AnalyzeArgs& a) {
  std::ifstream in(a.positions);
  if (!in) return report_error({ErrorCode::NotFound, "cannot read " + a.positions, false});
  std::string line;
  std::getline(in, line);  // header: file,exposure_s,x_px,y_px[,dark_file]
  std::map<std::pair<long, long>, FieldPoint> points;  // keyed by position to 1/1000 px
  cv::Size frame;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (f.size() < 4) return report_error({ErrorCode::BadInput, fmt::format("{} line {}: want file,exposure_s,x_px,y_px[,dark_file]", a.positions, n), false});
    char* end = nullptr;
    const double t = std::strtod(f[1].c_str(), &end), x = std::strtod(f[2].c_str(), nullptr), y = std::strtod(f[3].c_str(), nullptr);
    if (!(t > 0)) return report_error({ErrorCode::BadInput, fmt::format("{} line {}: exposure must be > 0 s", a.positions, n), false});
    auto img = load_linear_image(std::filesystem::path(a.frames) / f[0]);
    if (!img) return report_error(img.error());
    BracketFrame b{to_luminance(img->linear), t};
    if (f.size() >= 5 && !f[4].empty()) {
      auto dark = load_linear_image(std::filesystem::path(a.frames) / f[4]);
      if (!dark) return report_error(dark.error());
      b.linear = cv::max(b.linear - to_luminance(dark->linear), 0.0f);
    }
    frame = b.linear.size();
    auto& p = points[{std::lround(x * 1000), std::lround(y * 1000)}];
    p.expected = {x, y};
    p.bracket.push_back(b);
  }
  std::vector<FieldPoint> list;
  for (auto& [_, p] : points) list.push_back(std::move(p));
  auto r = analyze_psf_field(list, frame, a.max_radius);
  if (!r) return report_error(r.error());
  std::filesystem::create_directories(a.out);
  const auto dir = std::filesystem::path(a.out);
  std::ofstream(dir / "similarity.json") << r->report.dump(2) << "\n";
  cv::imwrite((dir / "heatmap.png").string(), r->heatmap);
  cv::imwrite((dir / "contact_sheet.png").string(), r->contact_sheet);
  if (a.json) {
    std::printf("%s\n", r->report["summary"].dump(2).c_str());
  } else {
    const auto& s = r->report["summary"];
    std::printf("%zu positions: %s scored, %s flagged; log-PSF similarity to the centre: min %s, median %s\n", list.size(), s["scored"].dump().c_str(),
                s["flagged"].dump().c_str(), s["min_log_ncc"].dump().c_str(), s["median_log_ncc"].dump().c_str());
    std::printf("wrote %s/similarity.json, heatmap.png, contact_sheet.png\n", a.out.c_str());
  }
  return 0;
}

}  // namespace

void add_psf_commands(CLI::App& app, Action& action) {
  auto* psf = app.add_subcommand("psf", "PSF similarity across the field: does the scattering flare keep its shape?");
  psf->require_subcommand(1);
  auto s = std::make_shared<SimArgs>();
  auto* sim = psf->add_subcommand("simulate", "Write bracketed frames of a point source at a grid of positions (sim lens) + positions.csv");
  sim->add_option("--out", s->out, "Directory")->required();
  sim->add_option("--lens", s->lens, "Lens state: clean oil dust fingerprint scratch heavy");
  sim->add_option("--grid", s->grid, "Positions NxM");
  sim->add_option("--size", s->size, "Frame WxH");
  sim->add_option("--stops", s->stops, "Exposures per position, 10x apart")->check(CLI::Range(1, 8));
  sim->add_option("--seed", s->seed, "Lens seed");
  sim->callback([&action, s] { action = [s] { return run_simulate(*s); }; });
  auto a = std::make_shared<AnalyzeArgs>();
  auto* an = psf->add_subcommand("analyze", "HDR-merge each position's bracket, extract the PSFs, compare them to the centre one");
  an->add_option("--frames", a->frames, "Directory of the frames")->required();
  an->add_option("--positions", a->positions, "CSV: file,exposure_s,x_px,y_px[,dark_file] (one row per exposure)")->required();
  an->add_option("--out", a->out, "Where similarity.json, heatmap.png and contact_sheet.png go")->required();
  an->add_option("--max-radius", a->max_radius, "Largest PSF crop half-size, px")->check(CLI::Range(8, 1024));
  an->add_flag("--json", a->json, "Print the summary as JSON");
  an->footer("Example:\n  flarerig psf simulate --out /tmp/psf --lens oil --grid 5x3\n"
             "  flarerig psf analyze --frames /tmp/psf --positions /tmp/psf/positions.csv --out /tmp/psf/result");
  an->callback([&action, a] { action = [a] { return run_analyze(*a); }; });
}

}  // namespace flarerig::cli
