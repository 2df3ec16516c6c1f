// flarerigd: the capture daemon. Foreground, logs to stderr, sd_notify READY when built with libsystemd,
// clean shutdown on SIGTERM / SIGINT. On start it reconciles disk and catalogue and resumes an open session.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <memory>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#ifdef FLARERIG_WITH_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

#include "daemon/api/engine_api.h"
#include "daemon/api/json_line_server.h"
#include "daemon/backends.h"
#include "daemon/engine/reconcile.h"
#include "mocks/firmware/sim_plate.h"
#include "mocks/sim/sim_camera.h"
#include "mocks/sim/sim_lens_operator.h"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

void notify([[maybe_unused]] const char* state) {
#ifdef FLARERIG_WITH_SYSTEMD
  sd_notify(0, state);
#endif
}

}  // namespace

int main(int argc, char** argv) {
  using namespace flarerig;
  CLI::App app{"flarerigd: the flarerig capture daemon. Walks an operator through clean -> GT -> degrade -> shoot,\n"
               "static-checks every shot, catalogues every pair, survives crashes; runs PSF similarity calibration runs\n"
               "(plate grid x exposure bracket, `flarerig calibrate`). Drive it with `flarerig`."};
  std::string root, socket, camera_spec, plate_spec, sim_faults, size = "1024x683";
  bool sim = false;
  std::uint64_t seed = 7;
  app.add_option("--root", root, "Dataset root (catalog.sqlite + sessions/)")->required();
  app.add_option("--socket", socket, "Unix socket to serve (default: $XDG_RUNTIME_DIR/flarerigd.sock, else ROOT/flarerigd.sock)");
  app.add_flag("--sim", sim, "Use the simulated rig (sim camera and sim lens)");
  app.add_option("--sim-faults", sim_faults, "Faults for --sim, e.g. bump@3,disconnect@5 (shot numbers count captures)");
  app.add_option("--sim-size", size, "Sim frame size WxH");
  app.add_option("--sim-seed", seed, "Sim scene seed");
  app.add_option("--camera", camera_spec, "Camera backend: gphoto2[:PORT] (see `flarerig devices`)");
  app.add_option("--plate", plate_spec, "Point-source plate: grbl:PATH, psfp:PATH, usb:VID:PID[:SERIAL], sim (with --sim: the sim plate "
                                        "is in front of the sim camera by default)");
  app.footer("Examples:\n  flarerigd --root /data/flare --sim\n  flarerigd --root /data/flare --camera gphoto2 --plate grbl:/dev/ttyUSB0 --socket /run/flarerig.sock\n"
             "  flarerigd --root /tmp/ds --camera gphoto2:ptpip:127.0.0.1:15740:15740     # the PTP/IP camera simulator");
  CLI11_PARSE(app, argc, argv);

  auto log = spdlog::stderr_color_mt("flarerigd");
  spdlog::set_default_logger(log);
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  if (sim == !camera_spec.empty()) {
    spdlog::error("choose exactly one of --sim and --camera SPEC");
    return 2;
  }
  if (socket.empty()) socket = default_socket_path(root);

  auto catalog = Catalog::open(root);
  if (!catalog) { spdlog::error("{}", catalog.error().message); return 3; }
  auto report = reconcile_dataset(*catalog);
  if (!report) { spdlog::error("reconcile: {}", report.error().message); return 1; }
  for (const auto& q : report->quarantined) spdlog::warn("quarantined {} -> {} (a file without a catalogue row)", q, report->quarantine_dir);
  for (const auto& m : report->missing) spdlog::warn("capture {} is missing on disk; marked 'missing'", m);

  std::unique_ptr<Camera> camera;
  std::unique_ptr<LensOperator> lens;
  std::unique_ptr<Plate> plate;
  if (sim) {
    int w = 0, h = 0;
    if (std::sscanf(size.c_str(), "%dx%d", &w, &h) != 2 || w < 128 || h < 128) { spdlog::error("--sim-size wants WxH, got '{}'", size); return 2; }
    auto faults = sim::parse_faults(sim_faults);
    if (!faults) { spdlog::error("{}", faults.error().message); return 2; }
    sim::SceneOptions scene;
    scene.size = {w, h};
    scene.seed = seed;
    auto world = std::make_shared<sim::SimWorld>(sim::make_night_scene(scene));
    sim::SimCameraOptions o;
    o.faults = *faults;
    if (plate_spec.empty() || plate_spec == "sim") {
      // The sim plate stands in front of the sim camera: what the plate driver lights and moves shows up in frames.
      auto coupled = sim::make_coupled_sim_plate(sim::lab_plate_optics(w, h));
      if (!coupled) { spdlog::error("{}", coupled.error().message); return 1; }
      plate = std::move(coupled->plate);
      o.extra_sources = coupled->sources;
    }
    camera = std::make_unique<sim::SimCamera>(world, o);
    lens = std::make_unique<sim::SimLensOperator>(world, scene);
  } else {
    auto c = make_default_registry().make_camera(camera_spec);
    if (!c) { spdlog::error("{}", c.error().message); return 2; }
    camera = std::move(*c);
    lens = std::make_unique<sim::NoLensOperator>();
  }

  if (!plate && !plate_spec.empty()) {
    auto p = make_default_registry().make_plate(plate_spec);
    if (!p) { spdlog::error("{}", p.error().message); return 2; }
    plate = std::move(*p);
  }
  if (plate) {
    if (auto s = plate->open(); !s) { spdlog::error("plate: {}", s.error().message); return s.error().code == ErrorCode::NotFound ? 3 : 4; }
    if (auto i = plate->info(); i) spdlog::info("plate {} {}: LEDs {}x{}, pitch {} mm", i->model, i->serial, i->led_columns, i->led_rows, i->led_pitch_mm);
    (void)plate->set_source(-1, 0);  // every source off: capture sessions shoot the scene, not the plate
  }

  JsonLineServer* server_ptr = nullptr;
  CaptureEngine engine(*catalog, *camera, *lens, [&](const nlohmann::json& event) {
    if (event.value("event", "") == "state") spdlog::info("state {} {}", event.value("state", ""), event.contains("prompt") && !event["prompt"].is_null() ? event["prompt"].value("text", "") : "");
    if (event.value("event", "") == "shot") spdlog::info("shot {}", event["shot"].dump());
    if (server_ptr) server_ptr->broadcast(event);
  });
  if (auto s = engine.restore(); !s) { spdlog::error("cannot resume the open session: {}", s.error().message); return 1; }
  if (engine.state() != EngineState::Idle) spdlog::info("resumed session {} in state {}", engine.status()["session_id"].dump(), to_string(engine.state()));
  CalibrationEngine calibration(*catalog, *camera, plate.get(), *lens, [&](const nlohmann::json& event) {
    const std::string kind = event.value("event", "");
    if (kind == "state") spdlog::info("calibration {} {}", event.value("state", ""), event.contains("fault") && event["fault"].is_string() ? event["fault"].get<std::string>() : "");
    if (kind == "calibration_frame") spdlog::info("calibration frame {}", event["frame"].dump());
    if (kind == "calibration_done") spdlog::info("calibration done {}", event["result"].dump());
    if (server_ptr) server_ptr->broadcast(event);
  });
  if (auto s = calibration.restore(); !s) { spdlog::error("cannot resume the open calibration run: {}", s.error().message); return 1; }
  if (calibration.active()) spdlog::info("resumed calibration run {} in state {}", calibration.status()["calibration_run_id"].dump(), to_string(calibration.state()));
  Engines engines{engine, calibration};

  auto server = JsonLineServer::listen(socket, [&](const std::string& method, const nlohmann::json& params, bool& subscribe) {
    return handle_request(engines, method, params, subscribe);
  });
  if (!server) { spdlog::error("{}", server.error().message); return server.error().code == ErrorCode::Claimed ? 4 : 1; }
  server_ptr = &*server;

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: poll() returns at once
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);

  spdlog::info("serving {} on {} ({})", root, socket, sim ? "sim rig" : camera_spec);
  notify("READY=1");
  while (!g_stop) {
    const bool work = engine.wants_work() || calibration.wants_work();
    server->poll_once(work ? 0 : 250);
    if (!g_stop && engine.wants_work()) engine.step();
    if (!g_stop && calibration.wants_work()) calibration.step();
  }
  notify("STOPPING=1");
  spdlog::info("shutting down (state {}{}); an open session or run resumes on the next start", to_string(engine.state()),
               calibration.active() ? ", calibration " + to_string(calibration.state()) : std::string());
  return 0;
}
