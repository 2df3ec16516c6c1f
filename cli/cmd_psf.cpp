// `flarerig psf simulate` (bracketed point-source frames from the sim, for trying the analysis) and
// `flarerig psf analyze` (the similarity of the PSF across the field, from frames captured anywhere).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli/commands.h"
#include "daemon/analysis/light_sources.h"
#include "daemon/analysis/psf_field.h"
#include "daemon/analysis/psf_field_input.h"
#include "drivers/core/csv.h"
#include "drivers/core/image_io.h"
#include "daemon/optics/renderer.h"

namespace flarerig::cli {
namespace {

struct SimArgs {
  std::string out, lens = "oil", grid = "5x3", size = "1024x683";
  int stops = 4;
  std::uint64_t seed = 5;
};

int run_simulate(const SimArgs& a) {
  int gx = 0, gy = 0, w = 0, h = 0;
  if (std::sscanf(a.grid.c_str(), "%dx%d", &gx, &gy) != 2 || gx < 1 || gy < 1)
    return report_error({ErrorCode::BadInput, "--grid wants NxM", false});
  if (std::sscanf(a.size.c_str(), "%dx%d", &w, &h) != 2 || w < 128 || h < 128)
    return report_error({ErrorCode::BadInput, "--size wants WxH", false});
  auto lens = optics::lens_preset(a.lens, a.seed);
  if (!lens) return report_error(lens.error());
  std::filesystem::create_directories(a.out);
  const optics::PsfSet psf = optics::make_psf_set(*lens, {});
  std::ofstream csv(std::filesystem::path(a.out) / "positions.csv");
  csv << "file,exposure_s,x_px,y_px\n";
  for (int j = 0; j < gy; ++j)
    for (int i = 0; i < gx; ++i) {
      const double x = (i + 0.5) * w / gx + 0.3, y = (j + 0.5) * h / gy + 0.7;
      optics::SimWorld world;
      world.background = cv::Mat::zeros(h, w, CV_32FC3);
      world.sources.push_back({x, y, 1.0, cv::Vec3d(1e4, 1e4, 1e4)});
      world.lens = *lens;
      const cv::Mat irr = to_luminance(optics::render_splat(world, psf, {}));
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

// Column positions of the positions CSV, from its header (file,exposure_s and either x_px,y_px or
// plate_x_mm,plate_y_mm; dark_file optional). Without a header: file,exposure_s,x_px,y_px[,dark_file].
struct CsvColumns {
  int file = 0, exposure = 1, x = 2, y = 3, dark = 4;
  bool plate = false;  // x, y are plate millimetres: the source is found in the frames
};

Result<CsvColumns> parse_header(const CsvRecord& header, const std::string& source) {
  const auto& h = header.fields;
  auto col = [&](const std::string& name) {
    const auto it = std::find(h.begin(), h.end(), name);
    return it == h.end() ? -1 : static_cast<int>(it - h.begin());
  };
  CsvColumns c;
  c.file = col("file");
  c.exposure = col("exposure_s");
  c.dark = col("dark_file");
  c.x = col("x_px");
  c.y = col("y_px");
  if (c.x < 0 && c.y < 0) {
    c.x = col("plate_x_mm");
    c.y = col("plate_y_mm");
    c.plate = true;
  }
  if (c.file < 0 || c.exposure < 0 || c.x < 0 || c.y < 0) {
    std::string got;
    for (const auto& f : h) got += (got.empty() ? "" : ",") + f;
    return fail(
        ErrorCode::BadInput,
        fmt::format("{} line {}: the positions header needs file,exposure_s and x_px,y_px or plate_x_mm,plate_y_mm "
                    "(dark_file optional), got '{}'",
                    source, header.line, got));
  }
  return c;
}

int run_analyze(const AnalyzeArgs& a) {
  auto records = read_csv_file(a.positions);
  if (!records) return report_error(records.error());
  CsvColumns cols;
  size_t first_row = 0;
  if (!records->empty() && std::ranges::find(records->front().fields, "file") != records->front().fields.end()) {
    auto c = parse_header(records->front(), a.positions);
    if (!c) return report_error(c.error());
    cols = *c;
    first_row = 1;  // without a header: the default columns
  }
  // Each position's bracket (and dark rate) is gathered, then made into a field point by the same code a
  // calibration run uses (daemon/analysis/psf_field_input.h: the source, the window, the dark model).
  struct Gathered {
    cv::Point2d at;  // px, or plate mm
    std::vector<BracketFrame> bracket;
    cv::Mat dark_per_s;
    double dark_exposure_s = 0;  // the longest-exposed dark wins (best signal to noise)
  };
  std::map<std::pair<long, long>, Gathered> points;  // keyed by position to 1/1000 (px or mm)
  cv::Size frame;
  for (size_t row = first_row; row < records->size(); ++row) {
    const CsvRecord& rec = (*records)[row];
    const auto& f = rec.fields;
    const int n = rec.line;
    const int need = std::max({cols.file, cols.exposure, cols.x, cols.y}) + 1;
    if (static_cast<int>(f.size()) < need)
      return report_error({ErrorCode::BadInput,
                           fmt::format("{} line {}: want {} columns, got {}", a.positions, n, need, f.size()), false});
    auto t = csv_number(rec, static_cast<size_t>(cols.exposure), a.positions, "exposure_s");
    if (!t) return report_error(t.error());
    if (!(*t > 0))
      return report_error({ErrorCode::BadInput,
                           fmt::format("{} line {}: exposure must be > 0 s, got '{}'", a.positions, n, *t), false});
    auto xs = csv_number(rec, static_cast<size_t>(cols.x), a.positions, cols.plate ? "plate_x_mm" : "x_px");
    if (!xs) return report_error(xs.error());
    auto ys = csv_number(rec, static_cast<size_t>(cols.y), a.positions, cols.plate ? "plate_y_mm" : "y_px");
    if (!ys) return report_error(ys.error());
    auto img = load_linear_image(std::filesystem::path(a.frames) / f[static_cast<size_t>(cols.file)]);
    if (!img) return report_error(img.error());
    cv::Mat lum = to_luminance(img->linear);
    if (!frame.empty() && lum.size() != frame)
      return report_error({ErrorCode::BadInput, "every frame of a field must have the same size", false});
    frame = lum.size();
    if (!cols.plate && (*xs < 0 || *ys < 0 || *xs >= frame.width || *ys >= frame.height))
      return report_error({ErrorCode::BadInput,
                           fmt::format("{} line {}: ({}, {}) px is outside the {}x{} frame", a.positions, n, *xs, *ys,
                                       frame.width, frame.height),
                           false});
    auto& g = points[{std::lround(*xs * 1000), std::lround(*ys * 1000)}];
    g.at = {*xs, *ys};
    g.bracket.push_back({lum, *t});
    if (cols.dark >= 0 && static_cast<int>(f.size()) > cols.dark && !f[static_cast<size_t>(cols.dark)].empty() &&
        *t > g.dark_exposure_s) {
      // A row's dark frame is shot at that row's exposure (source off).
      auto dark = load_linear_image(std::filesystem::path(a.frames) / f[static_cast<size_t>(cols.dark)]);
      if (!dark) return report_error(dark.error());
      g.dark_per_s = dark_rate(to_luminance(dark->linear), *t);
      g.dark_exposure_s = *t;
    }
  }
  std::vector<FieldPoint> list;
  std::vector<cv::Point2f> mm, px;
  for (auto& [_, g] : points) {
    const std::optional<cv::Point2d> where = cols.plate ? std::nullopt : std::optional<cv::Point2d>(g.at);
    auto pt = make_field_point(std::move(g.bracket), g.dark_per_s, where, a.max_radius);
    if (!pt) return report_error(pt.error());
    if (!*pt) {
      FieldPoint unseen;  // reported as outside the frame
      unseen.expected = {-1e6, -1e6};
      list.push_back(std::move(unseen));
      continue;
    }
    if (cols.plate) {
      mm.emplace_back(static_cast<float>(g.at.x), static_cast<float>(g.at.y));
      px.emplace_back(static_cast<float>((*pt)->expected.x), static_cast<float>((*pt)->expected.y));
    }
    list.push_back(std::move(**pt));
  }
  if (list.empty()) return report_error({ErrorCode::BadInput, a.positions + " lists no frames", false});
  const PlateHomography fit = cols.plate ? fit_plate_homography(mm, px) : PlateHomography{};
  const nlohmann::json homography = fit.matrix.empty() ? nlohmann::json(nullptr) : fit.to_json();
  const cv::Mat plate_mm_to_px = fit.matrix;
  auto r = analyze_psf_field(list, frame, a.max_radius, plate_mm_to_px);
  if (!r) return report_error(r.error());
  if (cols.plate) r->report["homography_plate_mm_to_px"] = homography;
  std::filesystem::create_directories(a.out);
  const auto dir = std::filesystem::path(a.out);
  std::ofstream(dir / "similarity.json") << r->report.dump(2) << "\n";
  cv::imwrite((dir / "heatmap.png").string(), r->heatmap);
  cv::imwrite((dir / "contact_sheet.png").string(), r->contact_sheet);
  if (a.json) {
    std::printf("%s\n", r->report["summary"].dump(2).c_str());
  } else {
    const auto& s = r->report["summary"];
    std::printf("%zu positions: %s scored, %s flagged; log-PSF similarity to the centre: min %s, median %s\n",
                list.size(), s["scored"].dump().c_str(), s["flagged"].dump().c_str(), s["min_log_ncc"].dump().c_str(),
                s["median_log_ncc"].dump().c_str());
    std::printf("wrote %s/similarity.json, heatmap.png, contact_sheet.png\n", a.out.c_str());
  }
  return 0;
}

}  // namespace

void add_psf_commands(CLI::App& app, Action& action) {
  auto* psf = app.add_subcommand("psf", "PSF similarity across the field: does the scattering flare keep its shape?");
  psf->require_subcommand(1);
  auto s = std::make_shared<SimArgs>();
  auto* sim = psf->add_subcommand(
      "simulate", "Write bracketed frames of a point source at a grid of positions (sim lens) + positions.csv");
  sim->add_option("--out", s->out, "Directory")->required();
  sim->add_option("--lens", s->lens, "Lens state: clean oil dust fingerprint scratch heavy");
  sim->add_option("--grid", s->grid, "Positions NxM");
  sim->add_option("--size", s->size, "Frame WxH");
  sim->add_option("--stops", s->stops, "Exposures per position, 10x apart")->check(CLI::Range(1, 8));
  sim->add_option("--seed", s->seed, "Lens seed");
  sim->callback([&action, s] { action = [s] { return run_simulate(*s); }; });
  auto a = std::make_shared<AnalyzeArgs>();
  auto* an = psf->add_subcommand("analyze",
                                 "HDR-merge each position's bracket, extract the PSFs, compare them to the centre one");
  an->add_option("--frames", a->frames, "Directory of the frames")->required();
  an->add_option(
        "--positions", a->positions,
        "CSV with a header, one row per exposure: file,exposure_s,x_px,y_px[,dark_file], or plate_x_mm,plate_y_mm "
        "instead of x_px,y_px (the source is found in the frames and the plate->pixel homography fitted)")
      ->required();
  an->add_option("--out", a->out, "Where similarity.json, heatmap.png and contact_sheet.png go")->required();
  an->add_option("--max-radius", a->max_radius, "Largest PSF crop half-size, px")->check(CLI::Range(8, 1024));
  an->add_flag("--json", a->json, "Print the summary as JSON");
  an->footer(
      "Example:\n  flarerig psf simulate --out /tmp/psf --lens oil --grid 5x3\n"
      "  flarerig psf analyze --frames /tmp/psf --positions /tmp/psf/positions.csv --out /tmp/psf/result");
  an->callback([&action, a] { action = [a] { return run_analyze(*a); }; });
}

}  // namespace flarerig::cli
