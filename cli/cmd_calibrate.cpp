// `flarerig calibrate`: a PSF similarity calibration run driven from the command line — the plate moves
// the point source over a grid, the camera shoots an exposure bracket (and a dark frame) at every point,
// every frame is written crash-safely and catalogued (kind psf / dark), the plate-mm -> image-px
// homography is fitted from the detected sources, and the field analysis is written next to the frames.
#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/commands.h"
#include "daemon/analysis/light_sources.h"
#include "daemon/analysis/psf_field.h"
#include "daemon/backends.h"
#include "daemon/capture/shot_recorder.h"
#include "drivers/core/image_io.h"
#include "mocks/firmware/sim_plate.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig::cli {
namespace {

struct CalibrateArgs {
  std::string root, camera, plate, grid = "5x3", brackets = "1/100000,1/10000,1/1000,1/100,1/10,1", sim_lens = "oil", label;
  double span_x = 140, span_y = 90;  // mm covered by the grid
  bool sim = false, dark = true, json = false;
  int settle_ms = 100, max_radius = 60;
};

Result<std::vector<double>> parse_brackets(const std::string& s) {
  std::vector<double> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    double v = 0;
    if (item.find('/') != std::string::npos) {
      double a = 0, b = 0;
      if (std::sscanf(item.c_str(), "%lf/%lf", &a, &b) != 2 || b <= 0) return fail(ErrorCode::BadInput, "bad bracket time '" + item + "'");
      v = a / b;
    } else {
      v = std::strtod(item.c_str(), nullptr);
    }
    if (!(v > 0)) return fail(ErrorCode::BadInput, "bracket times must be > 0 s, got '" + item + "'");
    out.push_back(v);
  }
  if (out.empty()) return fail(ErrorCode::BadInput, "--brackets wants shutter times, e.g. 1/1000,1/100,1/10");
  std::sort(out.begin(), out.end());
  return out;
}

int run_calibrate(const CalibrateArgs& a) {
  int gx = 0, gy = 0;
  if (std::sscanf(a.grid.c_str(), "%dx%d", &gx, &gy) != 2 || gx < 2 || gy < 2) return report_error({ErrorCode::BadInput, "--grid wants NxM (at least 2x2)", false});
  auto times = parse_brackets(a.brackets);
  if (!times) return report_error(times.error());
  if (a.sim == !a.camera.empty()) return report_error({ErrorCode::BadInput, "choose --sim, or --camera SPEC with --plate SPEC", false});
  auto catalog = Catalog::open(a.root);
  if (!catalog) return report_error(catalog.error());

  // The rig: a sim lab (black, the sim plate in front of the sim camera with a degraded lens) or real devices.
  std::unique_ptr<Camera> camera;
  std::unique_ptr<Plate> plate;
  if (a.sim) {
    sim::SceneOptions scene;
    scene.size = {1024, 683};
    auto world = std::make_shared<sim::SimWorld>(sim::make_night_scene(scene));
    world->background = cv::Mat::zeros(world->background.size(), CV_32FC3);  // a dark lab
    world->sources.clear();
    world->ghosts.clear();
    auto lens = sim::lens_preset(a.sim_lens, 5);
    if (!lens) return report_error(lens.error());
    world->lens = *lens;
    auto coupled = sim::make_coupled_sim_plate({2.8, 288, 180, 1e4, 1.0});
    if (!coupled) return report_error(coupled.error());
    plate = std::move(coupled->plate);
    sim::SimCameraOptions o;
    o.extra_sources = coupled->sources;
    camera = std::make_unique<sim::SimCamera>(world, o);
  } else {
    auto c = make_default_registry().make_camera(a.camera);
    if (!c) return report_error(c.error());
    camera = std::move(*c);
    auto p = make_default_registry().make_plate(a.plate.empty() ? "sim" : a.plate);
    if (!p) return report_error(p.error());
    plate = std::move(*p);
  }
  if (auto s = camera->open(); !s) return report_error(s.error());
  if (auto s = plate->open(); !s) return report_error(s.error());
  if (auto s = plate->home(); !s) return report_error(s.error());
  auto base = camera->settings();
  if (!base) return report_error(base.error());

  auto session = catalog->create_session("calibration", "PSF similarity: " + (a.label.empty() ? a.sim_lens : a.label), "{}", std::nullopt, std::nullopt);
  if (!session) return report_error(session.error());
  const std::string dir = fmt::format("calibrations/c{:04d}", *session);
  std::vector<FieldPoint> field;
  std::vector<cv::Point2f> plate_pts, px_pts;
  const auto t0 = std::chrono::steady_clock::now();
  for (int j = 0; j < gy; ++j)
    for (int i = 0; i < gx; ++i) {
      const double x = a.span_x * i / (gx - 1), y = a.span_y * j / (gy - 1);
      std::fprintf(stderr, "\rcalibrate: point %d/%d at (%.1f, %.1f) mm", j * gx + i + 1, gx * gy, x, y);
      if (auto s = plate->move_to(x, y); !s) return report_error(s.error());
      std::this_thread::sleep_for(std::chrono::milliseconds(a.settle_ms));
      FieldPoint pt;
      auto shoot = [&](const std::string& kind, double t, const std::string& stem) -> Result<Frame> {
        ExposureSettings e = *base;
        e.shutter_s = t;
        if (auto s = camera->lock(e); !s) return std::unexpected(s.error());
        auto shot = take_durable_shot(*camera, catalog->root(), stem);
        if (!shot) return std::unexpected(shot.error());
        CaptureRow row;
        row.kind = kind;
        row.seq = j * gx + i;
        auto id = commit_shot(*catalog, *shot, row, {});
        if (!id) return std::unexpected(id.error());
        return shot->frame;
      };
      if (a.dark) {
        if (auto s = plate->set_source(-1, 0); !s) return report_error(s.error());
        auto d = shoot("dark", times->back(), fmt::format("{}/p{:02d}{:02d}-dark", dir, j, i));
        if (!d) return report_error(d.error());
        pt.dark_per_s = to_luminance(d->linear) / times->back();
      }
      if (auto s = plate->set_source(0, 1.0); !s) return report_error(s.error());
      for (size_t k = 0; k < times->size(); ++k) {
        auto f = shoot("psf", (*times)[k], fmt::format("{}/p{:02d}{:02d}-e{}", dir, j, i, k));
        if (!f) return report_error(f.error());
        pt.bracket.push_back({to_luminance(f->linear), (*times)[k]});
      }
      // Where the source landed: the brightest blob of the shortest exposure.
      auto sources = detect_light_sources(pt.bracket.front().linear);
      if (sources.empty()) return report_error({ErrorCode::BadInput, fmt::format("no point source seen at plate ({:.1f}, {:.1f}) mm: is the LED in the field of view?", x, y), false});
      pt.expected = {sources[0].x_px, sources[0].y_px};
      plate_pts.emplace_back(static_cast<float>(x), static_cast<float>(y));
      px_pts.emplace_back(static_cast<float>(sources[0].x_px), static_cast<float>(sources[0].y_px));
      field.push_back(std::move(pt));
    }
  std::fprintf(stderr, "\n");
  (void)plate->set_source(-1, 0);
  const cv::Mat H = cv::findHomography(plate_pts, px_pts);
  double rms = 0;
  if (!H.empty()) {
    std::vector<cv::Point2f> proj;
    cv::perspectiveTransform(plate_pts, proj, H);
    for (size_t k = 0; k < proj.size(); ++k) rms += std::pow(cv::norm(proj[k] - px_pts[k]), 2);
    rms = std::sqrt(rms / static_cast<double>(proj.size()));
  }
  auto r = analyze_psf_field(field, field.front().bracket.front().linear.size(), a.max_radius);
  if (!r) return report_error(r.error());
  nlohmann::json h = nlohmann::json::array();
  for (int k = 0; k < 9 && !H.empty(); ++k) h.push_back(H.at<double>(k / 3, k % 3));
  r->report["homography_plate_mm_to_px"] = {{"matrix", h}, {"rms_px", rms}};
  r->report["run"] = {{"session_id", *session}, {"grid", a.grid}, {"brackets_s", *times}, {"dark", a.dark}, {"lens", a.label.empty() ? a.sim_lens : a.label},
                      {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  const auto out = catalog->root() / dir;
  std::ofstream(out / "similarity.json") << r->report.dump(2) << "\n";
  cv::imwrite((out / "heatmap.png").string(), r->heatmap);
  cv::imwrite((out / "contact_sheet.png").string(), r->contact_sheet);
  (void)catalog->append_event(*session, "calibration", r->report["summary"].dump());
  (void)catalog->end_session(*session, "done", "");
  if (a.json) {
    std::printf("%s\n", nlohmann::json{{"summary", r->report["summary"]}, {"homography_rms_px", rms}, {"dir", out.string()}}.dump(2).c_str());
  } else {
    const auto& s = r->report["summary"];
    std::printf("%d x %d points, %zu exposures each%s: log-PSF similarity to the centre min %s, median %s; plate->pixel homography RMS %.2f px\n",
                gx, gy, times->size(), a.dark ? " + dark" : "", s["min_log_ncc"].dump().c_str(), s["median_log_ncc"].dump().c_str(), rms);
    std::printf("wrote %s/{similarity.json, heatmap.png, contact_sheet.png} and %d catalogued frames\n", out.c_str(),
                gx * gy * static_cast<int>(times->size() + (a.dark ? 1 : 0)));
  }
  return 0;
}

}  // namespace

void add_calibrate_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<CalibrateArgs>();
  auto* c = app.add_subcommand("calibrate", "PSF similarity calibration run: plate grid x exposure bracket, catalogued, analysed");
  c->add_option("--root", a->root, "Dataset root (frames go to calibrations/cNNNN/)")->required();
  c->add_flag("--sim", a->sim, "Sim lab: sim plate in front of the sim camera");
  c->add_option("--sim-lens", a->sim_lens, "Sim lens state: clean oil dust fingerprint scratch heavy");
  c->add_option("--camera", a->camera, "Camera backend (gphoto2[:PORT])");
  c->add_option("--plate", a->plate, "Plate backend (grbl:PATH, psfp:PATH, usb:VID:PID)");
  c->add_option("--grid", a->grid, "Grid of source positions NxM");
  c->add_option("--span", a->span_x, "Plate travel covered by the grid in X, mm");
  c->add_option("--span-y", a->span_y, "Plate travel covered by the grid in Y, mm");
  c->add_option("--brackets", a->brackets, "Shutter times, e.g. 1/1000,1/100,1/10 or 0.001,0.01");
  c->add_option("--settle-ms", a->settle_ms, "Wait after each move");
  c->add_option("--max-radius", a->max_radius, "Largest PSF crop half-size, px");
  c->add_option("--label", a->label, "Lens state label stored with the run (clean / degradation)");
  auto nodark = std::make_shared<bool>(false);
  c->add_flag("--no-dark", *nodark, "No dark frame per point");
  c->add_flag("--json", a->json, "Print the summary as JSON");
  c->footer("Example:\n  flarerig calibrate --root /tmp/ds --sim --sim-lens oil --grid 5x3\nThe bracket must reach the faint tails (the default spans 1/100000 s to 1 s): too short a bracket scores noise.");
  c->callback([&action, a, nodark] {
    a->dark = !*nodark;
    action = [a] { return run_calibrate(*a); };
  });
}

}  // namespace flarerig::cli
