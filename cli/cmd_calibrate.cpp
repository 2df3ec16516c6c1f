// `flarerig calibrate`: a PSF similarity calibration run — the plate moves the point source over a grid,
// the camera shoots a dark frame and an exposure bracket at every point, every frame is written
// crash-safely and catalogued, the plate-mm -> image-px homography is fitted from the detected sources,
// and the field analysis is written into the run's folder and the catalogue.
//
// Two ways to run it, one engine (EngineCore with the calibration kind) either way:
//   on flarerigd (default): the daemon's camera and plate; pause / resume / abort from any terminal.
//   standalone (--sim, or --camera SPEC --plate SPEC): in this process; an interrupted run resumes when
//   the same command is given again on the same root.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/calibrate_print.h"
#include "daemon/catalog/catalog_location.h"
#include "cli/client.h"
#include "cli/commands.h"
#include "compose/backends.h"
#include "daemon/catalog/calibration_store.h"
#include "daemon/engine/kind_registry.h"
#include "daemon/engine/kinds/calibration/calibration_kind.h"
#include "daemon/engine/kinds/calibration/calibration_analysis.h"
#include "daemon/engine/session_start.h"
#include "drivers/core/csv.h"

namespace flarerig::cli {
namespace {

struct CalibrateArgs {
  std::int64_t reanalyse = 0;
  std::string root, camera, plate, grid = "5x3", brackets = "1/100000,1/10000,1/1000,1/100,1/10,1", lens_state, notes,
                                   points_file, origin;
  double span_x = 140, span_y = 90, level = 1.0;
  bool sim = false, no_dark = false, json = false, detach = false;
  int settle_ms = 100, max_radius = 60, source = 0, iso = 0;
  double similarity_threshold = 0.95, pixel_pitch_um = 0;
  double aperture = 0;
};

std::atomic<bool> g_interrupted{false};

// x_mm,y_mm per line (header optional), as any CSV writer writes it (drivers/core/csv.h).
Result<std::vector<PlatePoint>> read_points(const std::string& path) {
  auto records = read_csv_file(path);
  if (!records) return std::unexpected(records.error());
  std::vector<PlatePoint> out;
  for (const auto& rec : *records) {
    if (rec.fields[0] == "x_mm") continue;
    if (rec.fields.size() < 2)
      return fail(ErrorCode::BadInput,
                  fmt::format("{} line {}: want x_mm,y_mm, got {} field(s)", path, rec.line, rec.fields.size()));
    auto x = csv_number(rec, 0, path, "x_mm");
    if (!x) return std::unexpected(x.error());
    auto y = csv_number(rec, 1, path, "y_mm");
    if (!y) return std::unexpected(y.error());
    out.push_back({*x, *y});
  }
  if (out.size() < 2) return fail(ErrorCode::BadInput, path + ": give at least two points");
  return out;
}

Result<CalibrationPlan> build_plan(const CalibrateArgs& a) {
  CalibrationPlan p;
  p.lens_state = a.lens_state.empty() && a.sim ? "oil" : a.lens_state;
  if (p.lens_state.empty())
    return fail(ErrorCode::BadInput,
                "say what is on the lens: --lens-state clean | oil | dust | ... (stored with the run)");
  p.notes = a.notes;
  auto grid = parse_grid(a.grid);
  if (!grid) return std::unexpected(grid.error());
  std::tie(p.grid_x, p.grid_y) = *grid;
  p.span_x_mm = a.span_x;
  p.span_y_mm = a.span_y;
  if (!a.origin.empty() && std::sscanf(a.origin.c_str(), "%lf,%lf", &p.origin_x_mm, &p.origin_y_mm) != 2)
    return fail(ErrorCode::BadInput, "--origin wants X,Y in mm");
  if (!a.points_file.empty()) {
    auto pts = read_points(a.points_file);
    if (!pts) return std::unexpected(pts.error());
    p.points = *pts;
  }
  auto times = parse_brackets(a.brackets);
  if (!times) return std::unexpected(times.error());
  p.brackets_s = *times;
  p.dark = !a.no_dark;
  p.settle_ms = a.settle_ms;
  p.source = a.source;
  p.level = a.level;
  p.max_radius = a.max_radius;
  p.similarity_threshold = a.similarity_threshold;
  p.pixel_pitch_um = a.pixel_pitch_um;
  // Validate exactly as the daemon will.
  auto checked = calibration_plan_from_json(calibration_plan_to_json(p));
  if (!checked) return checked;
  if (a.iso > 0) checked->requested.iso = a.iso;  // the rest as the camera is set
  if (a.aperture > 0) checked->requested.aperture_f = a.aperture;
  return checked;
}

// Analyses a finished run again from its catalogued frames (another --max-radius, or after a failed
// analysis): rewrites its report files and its points' metrics.
struct GivenOptions {
  bool max_radius = false, threshold = false, pitch = false;
};

int run_reanalyse(const CalibrateArgs& a, GivenOptions given) {
  auto catalog = open_catalog(rig_catalog_at(a.root));
  if (!catalog) return report_error(catalog.error());
  auto run = load_calibration_run(*catalog, a.reanalyse);
  if (!run) return report_error(run.error());
  if (run->state != "done")
    return report_error(
        {ErrorCode::BadInput,
         fmt::format("calibration run {} is {}: only a finished run is re-analysed", a.reanalyse, run->state), false});
  auto plan = calibration_plan_from_json(nlohmann::json::parse(run->plan_json, nullptr, false));
  if (!plan) return report_error(plan.error());
  if (given.max_radius) plan->max_radius = a.max_radius;
  if (given.threshold) plan->similarity_threshold = a.similarity_threshold;
  if (given.pitch) plan->pixel_pitch_um = a.pixel_pitch_um;
  if (auto checked = calibration_plan_from_json(calibration_plan_to_json(*plan)); !checked)
    return report_error(checked.error());
  auto out = analyse_calibration_run(*catalog, run->id, *plan, fmt::format("calibrations/c{:04d}", run->id));
  if (!out) return report_error(out.error());
  {
    auto tx = Transaction::begin(catalog->db());
    if (!tx) return report_error(tx.error());
    if (auto s = store_calibration_outcome(*catalog, run->id, *out); !s) return report_error(s.error());
    if (auto e = catalog->append_event(run->session_id, "calibration_reanalysed",
                                       nlohmann::json{{"max_radius", plan->max_radius},
                                                      {"similarity_threshold", plan->similarity_threshold},
                                                      {"pixel_pitch_um", plan->pixel_pitch_um},
                                                      {"summary", out->summary}}
                                           .dump());
        !e)
      return report_error(e.error());
    if (auto c = tx->commit(); !c) return report_error(c.error());
  }
  const nlohmann::json status = {{"state", "done"},
                                 {"calibration_run_id", run->id},
                                 {"lens_state", run->lens_state},
                                 {"result",
                                  {{"summary", out->summary},
                                   {"homography_rms_px", out->homography_rms_px},
                                   {"report_dir", out->report_dir},
                                   {"frames", out->frames}}}};
  return print_calibration_result(status, a.json, a.root);
}

int run_standalone(const CalibrateArgs& a) {
  auto plan = build_plan(a);
  if (!plan) return report_error(plan.error());
  auto catalog = open_catalog(rig_catalog_at(a.root));
  if (!catalog) return report_error(catalog.error());
  SimRigOptions so;  // the sim lab: the plate in front of a 1024 x 683 sim camera
  auto rig = a.sim ? make_sim_rig(so) : make_rig(a.camera, a.plate);
  if (!rig) return report_error(rig.error());
  // Same engine as flarerigd, on this thread: nothing else has to answer while it waits on a device.
  CalibrationProgress progress;
  EngineCore engine(*catalog, [&](const nlohmann::json& e) {
    if (e.contains("progress")) progress.update(e["progress"]);
  });
  if (auto s = restore_open_session(engine, *catalog, *rig); !s) return report_error(s.error());
  if (engine.open() && !dynamic_cast<const CalibrationKind*>(engine.kind())) {
    const auto* open = find_kind(engine.kind()->name());
    return report_error({ErrorCode::BadInput,
                         "a " + (open ? open->noun : engine.kind()->name()) +
                             " of this dataset is still open: finish or abort it first",
                         false});
  }
  if (engine.open()) {
    std::fprintf(stderr, "calibrate: resuming calibration run %s (state %s); the new options are not used\n",
                 engine.status()["calibration_run_id"].dump().c_str(), to_string(engine.state()).c_str());
    if (engine.state() != EngineState::Running)
      if (auto s = engine.resume(); !s) return report_error(s.error());
  } else if (auto s = start_calibration(engine, *catalog, *rig, *plan); !s) {
    return report_error(s.error());
  }
  static EngineCore* interruptible = nullptr;
  interruptible = &engine;
  std::signal(SIGINT, [](int) {
    g_interrupted = true;
    if (interruptible) interruptible->interrupt();  // an atomic store: cuts a plate move or capture short
  });
  while (engine.wants_work()) {
    if (g_interrupted) {
      interruptible = nullptr;  // the engine goes away with this function
      engine.clear_interrupt();
      (void)engine.pause(true);
      std::fprintf(stderr, "\ncalibrate: interrupted; run the same command again to resume\n");
      return 130;
    }
    engine.step();
  }
  interruptible = nullptr;
  return print_calibration_result(engine.status(), a.json, a.root);
}

int run_on_daemon(const CalibrateArgs& a, const DaemonAddress& daemon) {
  auto plan = build_plan(a);
  if (!plan) return report_error(plan.error());
  // calibrate's own --root also says where flarerigd --root puts its socket without XDG_RUNTIME_DIR.
  const std::string root = a.root.empty() ? daemon.root : a.root;
  const std::string path = resolve_socket({daemon.socket, root});
  if (path.empty())
    return report_error(
        {ErrorCode::BadInput,
         "which flarerigd? give --socket PATH or --root DIR (or run standalone: --sim / --camera --plate)", false});
  auto events = DaemonClient::connect(path);
  if (!events) {
    return report_error(
        {events.error().code,
         events.error().message +
             "\n  (is flarerigd running? or run standalone: --sim, or --camera SPEC --plate SPEC with --root DIR)",
         false});
  }
  if (auto s = events->call("subscribe"); !s) return report_error(s.error());
  auto client = DaemonClient::connect(path);
  if (!client) return report_error(client.error());
  auto started = client->call("calibrate", {{"plan", calibration_plan_to_json(*plan)}});
  if (!started) return report_error(started.error());
  const auto run_id = (*started)["calibration"]["calibration_run_id"];
  if (a.detach) {
    if (a.json)
      std::printf("%s\n", (*started)["calibration"].dump(2).c_str());
    else
      std::printf("calibration run %s started on flarerigd; follow it with `flarerig watch`\n", run_id.dump().c_str());
    return 0;
  }
  CalibrationProgress progress;
  for (;;) {
    auto e = events->next_event(-1);
    if (!e) return report_error(e.error());
    if (e->value("mode", "") != "calibration" || (*e)["calibration_run_id"] != run_id) continue;
    if (e->contains("progress")) progress.update((*e)["progress"]);
    const std::string kind = e->value("event", ""), state = e->value("state", "");
    if (kind == "state" && (state == "done" || state == "aborted" || state == "suspended")) {
      auto st = client->call("status");
      if (!st) return report_error(st.error());
      // The daemon says where its dataset is: paths come out absolute without --root too.
      const std::string where = root.empty() ? (*st)["calibration"].value("root", "") : root;
      return print_calibration_result((*st)["calibration"], a.json, where);
    }
    if (kind == "state" && state == "paused" && !a.json)
      std::fprintf(stderr, "\ncalibrate: paused (flarerig resume continues it)\n");
  }
}

}  // namespace

void add_calibrate_command(CLI::App& app, Action& action, const DaemonAddress& daemon) {
  auto a = std::make_shared<CalibrateArgs>();
  auto* c = app.add_subcommand("calibrate",
                               "PSF similarity calibration run: plate grid x exposure bracket, catalogued, analysed");
  c->add_option("--root", a->root, "Dataset root (frames go to calibrations/cNNNN/frames/); standalone: required");
  c->add_flag("--sim", a->sim, "Standalone, sim lab: sim plate in front of the sim camera, dark room");
  c->add_option("--camera", a->camera, "Standalone with real devices: camera backend (gphoto2[:PORT])");
  c->add_option("--plate", a->plate, "Standalone with real devices: plate backend (grbl:PATH, psfp:PATH, usb:VID:PID)");
  c->add_option(
      "--lens-state,--label,--sim-lens", a->lens_state,
      "What is on the lens (clean, oil, dust, fingerprint, scratch, heavy, or your id); "
      "with --sim it also sets the sim lens (default oil; oil:d=MM puts it MM before the stop, glass=MM its radius)");
  c->add_option("--notes", a->notes, "Free text stored with the run");
  c->add_option("--grid", a->grid, "Grid of source positions NxM")->capture_default_str();
  c->add_option("--origin", a->origin, "Plate position of the first grid point, X,Y mm (default 0,0)");
  c->add_option("--span", a->span_x, "Plate travel covered by the grid in X, mm")->capture_default_str();
  c->add_option("--span-y", a->span_y, "Plate travel covered by the grid in Y, mm")->capture_default_str();
  c->add_option("--points", a->points_file, "Explicit positions instead of the grid: a file of x_mm,y_mm lines");
  c->add_option("--brackets", a->brackets, "Shutter times, e.g. 1/1000,1/100,1/10 or 0.001,0.01")
      ->capture_default_str();
  c->add_option("--settle-ms", a->settle_ms, "Wait after each move before the first frame")->capture_default_str();
  c->add_option("--source", a->source, "Which LED of the plate is the point source")->capture_default_str();
  c->add_option("--level", a->level, "LED level, 0..1")->capture_default_str();
  c->add_option("--iso", a->iso, "ISO for every frame (default: the camera's)");
  c->add_option("--aperture", a->aperture, "f-number for every frame (default: the camera's)");
  c->add_option("--max-radius", a->max_radius, "Largest PSF crop half-size, px")->capture_default_str();
  c->add_option("--similarity-threshold", a->similarity_threshold,
                "Field radius: the distance from the reference at which the log-PSF similarity first falls below this")
      ->capture_default_str();
  c->add_option("--pixel-pitch-um", a->pixel_pitch_um,
                "Sensor pixel pitch, for field angles and the contamination's distance d (default: a 36 mm wide sensor "
                "is assumed)");
  c->add_flag("--no-dark", a->no_dark, "No dark frame per point");
  c->add_flag("--detach", a->detach, "On flarerigd: start the run and return (follow with flarerig watch)");
  c->add_flag("--json", a->json, "Print the run's final status as JSON");
  c->add_option("--reanalyse", a->reanalyse,
                "Analyse finished run RUN again from its catalogued frames (with --root; --max-radius, "
                "--similarity-threshold, --pixel-pitch-um may change)");
  c->footer(
      "Examples:\n"
      "  flarerig calibrate --root /tmp/ds --sim --lens-state oil --grid 5x3          # standalone sim lab\n"
      "  flarerig calibrate --root /tmp/ds --sim --lens-state oil:d=20 --grid 7x5     # sim oil 20 mm before the stop\n"
      "  flarerigd --root /data/ds --camera gphoto2 --plate grbl:/dev/ttyUSB0 &\n"
      "  flarerig calibrate --root /data/ds --lens-state oil-03 --grid 7x5 --brackets 1/4000,1/500,1/60,1/8,1\n"
      "  flarerig calibrate --root /data/ds --reanalyse 3 --max-radius 90              # a finished run, analysed "
      "again\n"
      "The report gives similarity against distance from the reference (field_curve.png), the radius within which it "
      "stays\n"
      ">= --similarity-threshold (drawn on heatmap.png) and the fitted distance d of the contamination from the stop.\n"
      "The bracket must reach the faint tails (the default spans 1/100000 s to 1 s): too short a bracket scores "
      "noise.\n"
      "pause / resume / abort --reason work on a run on flarerigd as on a capture session.");
  auto* max_radius_opt = c->get_option("--max-radius");
  auto* threshold_opt = c->get_option("--similarity-threshold");
  auto* pitch_opt = c->get_option("--pixel-pitch-um");
  c->callback([&action, &daemon, a, max_radius_opt, threshold_opt, pitch_opt] {
    const GivenOptions given{max_radius_opt->count() > 0, threshold_opt->count() > 0, pitch_opt->count() > 0};
    action = [a, &daemon, given] {
      if (a->reanalyse > 0) {
        if (a->root.empty()) return report_error({ErrorCode::BadInput, "--reanalyse needs --root DIR", false});
        return run_reanalyse(*a, given);
      }
      if (a->sim && !a->camera.empty())
        return report_error({ErrorCode::BadInput, "choose --sim or --camera SPEC, not both", false});
      if (a->sim || !a->camera.empty()) {
        if (a->root.empty()) return report_error({ErrorCode::BadInput, "a standalone run needs --root DIR", false});
        if (!a->sim && a->plate.empty())
          return report_error({ErrorCode::BadInput, "--camera needs --plate SPEC too (the point source)", false});
        return run_standalone(*a);
      }
      if (!a->plate.empty())
        return report_error({ErrorCode::BadInput,
                             "--plate is for a standalone run (with --camera); flarerigd uses its own --plate", false});
      return run_on_daemon(*a, daemon);
    };
  });
}

// Catalogue queries for calibration runs.
void add_calibration_queries(CLI::App* catalog, Action& action) {
  auto root = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto* list = catalog->add_subcommand("calibrations",
                                       "PSF similarity calibration runs: lens state, points, frames, worst similarity");
  list->add_option("--root", *root, "Dataset root")->required();
  list->add_flag("--json", *json, "JSON array");
  list->callback([&action, root, json] {
    action = [root, json] {
      auto cat = open_catalog_read_only(rig_catalog_at(*root));
      if (!cat) return report_error(cat.error());
      auto runs = list_calibrations(*cat);
      if (!runs) return report_error(runs.error());
      if (*json) {
        std::printf("%s\n", runs->dump(2).c_str());
        return 0;
      }
      std::printf("%-4s %-16s %-9s %6s %6s %10s %9s  %s\n", "run", "lens state", "state", "points", "frames", "min ncc",
                  "H rms px", "report");
      for (const auto& r : *runs)
        std::printf("%-4s %-16s %-9s %6s %6s %10s %9s  %s\n", r["id"].dump().c_str(), r.value("lens_state", "").c_str(),
                    r.value("state", "").c_str(), r["points"].dump().c_str(), r["frames"].dump().c_str(),
                    r["min_log_ncc"].is_number() ? fmt::format("{:.4f}", r["min_log_ncc"].get<double>()).c_str() : "-",
                    r["homography_rms_px"].is_number()
                        ? fmt::format("{:.3f}", r["homography_rms_px"].get<double>()).c_str()
                        : "-",
                    r["report_dir"].is_string() ? r["report_dir"].get<std::string>().c_str() : "-");
      return 0;
    };
  });
  auto id = std::make_shared<std::int64_t>(0);
  auto* one = catalog->add_subcommand("calibration",
                                      "One calibration run: the field radius and fitted d, then each grid point (plate "
                                      "position, where the source landed, metrics)");
  one->add_option("RUN", *id, "Calibration run id (see catalog calibrations)")->required();
  one->add_option("--root", *root, "Dataset root")->required();
  one->add_flag("--json", *json, "JSON object: calibration_run_id, lens_state, state, field_similarity, points");
  one->callback([&action, root, json, id] {
    action = [root, json, id] {
      auto cat = open_catalog_read_only(rig_catalog_at(*root));
      if (!cat) return report_error(cat.error());
      auto pts = calibration_points(*cat, *id);
      if (!pts) return report_error(pts.error());
      auto run = calibration_run_json(*cat, *id);
      if (!run) return report_error(run.error());
      const nlohmann::json field = (*run)["summary"].is_object() && (*run)["summary"].contains("field_similarity")
                                       ? (*run)["summary"]["field_similarity"]
                                       : nlohmann::json(nullptr);
      if (*json) {
        std::printf("%s\n", nlohmann::json{{"calibration_run_id", *id},
                                           {"lens_state", (*run)["lens_state"]},
                                           {"state", (*run)["state"]},
                                           {"field_similarity", field},
                                           {"points", *pts}}
                                .dump(2)
                                .c_str());
        return 0;
      }
      std::printf("calibration run %lld (%s, %s)\n%s\n", static_cast<long long>(*id),
                  (*run).value("lens_state", "").c_str(), (*run).value("state", "").c_str(),
                  field_similarity_line(field).c_str());
      // Points are numbered from 1 as `calibrate` prints them (the JSON keeps the 0-based idx).
      std::printf("%-5s %8s %8s %8s %8s %8s %8s %6s %6s %7s %6s  %s\n", "point", "plate x", "plate y", "x px", "y px",
                  "log ncc", "spectrum", "EE50", "EE80", "streak", "coh", "reason");
      auto num = [](const nlohmann::json& v, const char* f) {
        return v.is_number() ? fmt::format(fmt::runtime(f), v.get<double>()) : std::string("-");
      };
      for (const auto& p : *pts)
        std::printf("%-5d %8s %8s %8s %8s %8s %8s %6s %6s %7s %6s  %s\n", p.value("idx", 0) + 1,
                    num(p["plate_x_mm"], "{:.1f}").c_str(), num(p["plate_y_mm"], "{:.1f}").c_str(),
                    num(p["x_px"], "{:.2f}").c_str(), num(p["y_px"], "{:.2f}").c_str(),
                    num(p["log_ncc"], "{:.4f}").c_str(), num(p["spectrum_ncc"], "{:.4f}").c_str(),
                    num(p["ee50_px"], "{:.0f}").c_str(), num(p["ee80_px"], "{:.0f}").c_str(),
                    num(p["streak_deg"], "{:.0f}").c_str(), num(p["streak_coherence"], "{:.2f}").c_str(),
                    p.value("reason", "").c_str());
      return 0;
    };
  });
}

}  // namespace flarerig::cli
