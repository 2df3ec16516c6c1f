// flarerigd: the capture daemon. Foreground, logs to stderr, sd_notify READY when built with libsystemd,
// clean shutdown on SIGTERM / SIGINT. On start it reconciles disk and catalogue and resumes an open session.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include <grp.h>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#ifdef FLARERIG_WITH_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

#include "daemon/api/engine_api.h"
#include "daemon/api/json_line_server.h"
#include "compose/backends.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/engine/engine_host.h"
#include "daemon/engine/reconcile.h"
#include "daemon/flarerigd/root_lock.h"
#include "daemon/http/http_server.h"
#include "drivers/core/crash_point.h"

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
  CLI::App app{
      "flarerigd: the flarerig capture daemon. Walks an operator through clean -> GT -> degrade -> shoot,\n"
      "static-checks every shot, catalogues every pair, survives crashes; runs PSF similarity calibration runs\n"
      "(plate grid x exposure bracket, `flarerig calibrate`). Drive it with `flarerig`."};
  std::string root, socket, camera_spec, plate_spec, sim_faults, allow_group, size = "1024x683";
  std::string http, catalog_url;
  bool sim = false, list_crash_points = false, http_expose = false;
  std::uint64_t seed = 7;
  int capture_ms = 0;
  auto* root_opt = app.add_option("--root", root, "Dataset root (catalog.sqlite + sessions/)");
  app.add_option("--catalog", catalog_url,
                 "Keep the catalogue on the lab's PostgreSQL server instead of ROOT/catalog.sqlite: a "
                 "postgresql:// URL (docs/lab.md). The rig's rows go straight into the shared catalogue; "
                 "the files stay under --root")
      ->envname("FLARERIG_CATALOG");
  app.add_option("--socket", socket,
                 "Unix socket to serve (default: $XDG_RUNTIME_DIR/flarerigd.sock, else ROOT/flarerigd.sock)");
  app.add_option("--allow-group", allow_group,
                 "Also serve the members of this group (a shared lab machine): the socket becomes mode 0660 "
                 "in GROUP. Without it only this user (and root) may connect; others are refused with a message");
  app.add_flag("--sim", sim, "Use the simulated rig (sim camera and sim lens)");
  app.add_option("--sim-faults", sim_faults,
                 "Faults for --sim, e.g. bump@3,disconnect@5 (shot numbers count the sim camera's captures on this "
                 "dataset root, across restarts)");
  app.add_option("--sim-size", size, "Sim frame size WxH");
  app.add_option("--sim-seed", seed, "Sim scene seed");
  app.add_option("--sim-capture-ms", capture_ms,
                 "How long a sim capture takes, ms (a real body: exposure + readout + download)");
  app.add_option(
      "--http", http,
      "Serve the operator page and its HTTP API on HOST:PORT (e.g. 127.0.0.1:8080; port 0: any free one). The URL "
      "with its access token is printed; the token is also written 0600 next to the socket (flarerigd-http.token)");
  app.add_flag("--http-expose", http_expose,
               "Allow --http on an address other than loopback: anyone on that network who gets the token can run "
               "and abort sessions, over plain HTTP");
  app.add_flag("--crash-points", list_crash_points,
               "Print the crash points FLARERIG_CRASH_AT=NAME:N can kill at, one per line, and exit");
  app.add_option(
      "--camera", camera_spec,
      "Camera backend: gphoto2[:PORT] (see `flarerig devices`), or sim[:FAULTS] (the same sim rig as --sim)");
  app.add_option("--plate", plate_spec,
                 "Point-source plate: grbl:PATH, psfp:PATH, usb:VID:PID[:SERIAL], sim (with --sim: the sim plate "
                 "is in front of the sim camera by default)");
  app.footer(
      "Examples:\n  flarerigd --root /data/flare --sim\n  flarerigd --root /data/flare --camera gphoto2 --plate "
      "grbl:/dev/ttyUSB0 --socket /run/flarerig.sock\n"
      "  flarerigd --root /data/flare --sim --catalog postgresql://lab-db/flarerig     # the lab's catalogue\n"
      "  flarerigd --root /data/flare --sim --http 127.0.0.1:8080      # then open the printed URL in a browser\n"
      "  flarerigd --root /tmp/ds --camera gphoto2:ptpip:127.0.0.1:15740:15740     # the PTP/IP camera simulator");
  CLI11_PARSE(app, argc, argv);
  if (list_crash_points) {
    for (const char* p : kCrashPoints) std::printf("%s\n", p);
    return 0;
  }
  if (root_opt->count() == 0) {
    std::fprintf(stderr, "flarerigd: --root DIR is required (the dataset root: catalog.sqlite + sessions/)\n");
    return 2;
  }

  auto log = spdlog::stderr_color_mt("flarerigd");
  spdlog::set_default_logger(log);
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  if (sim == !camera_spec.empty()) {
    spdlog::error("choose exactly one of --sim and --camera SPEC");
    return 2;
  }
  if (socket.empty()) socket = default_socket_path(root);
  HttpOptions http_options;
  if (!http.empty()) {
    const auto colon = http.rfind(':');
    http_options.host = colon == std::string::npos ? "" : http.substr(0, colon);
    if (http_options.host.size() > 2 && http_options.host.front() == '[' && http_options.host.back() == ']')
      http_options.host = http_options.host.substr(1, http_options.host.size() - 2);
    if (colon == std::string::npos || http_options.host.empty() ||
        std::sscanf(http.c_str() + colon + 1, "%d", &http_options.port) != 1 || http_options.port < 0 ||
        http_options.port > 65535) {
      spdlog::error("--http wants HOST:PORT (e.g. 127.0.0.1:8080), got '{}'", http);
      return 2;
    }
    if (!is_loopback_host(http_options.host) && !http_expose) {
      spdlog::error(
          "--http {}: not a loopback address. Serving there lets anyone on that network who has the token start, pause "
          "and "
          "abort sessions and see every image, over plain HTTP; add --http-expose if that is what you want",
          http);
      return 2;
    }
    http_options.root = root;
    http_options.catalog_url = catalog_url;
    http_options.token_file = std::filesystem::path(socket).parent_path() / "flarerigd-http.token";
  }
  std::optional<gid_t> allowed_gid;
  if (!allow_group.empty()) {
    const group* g = ::getgrnam(allow_group.c_str());
    if (!g) {
      spdlog::error("--allow-group: no group named '{}'", allow_group);
      return 2;
    }
    allowed_gid = g->gr_gid;
  }

  // Before anything reads the root (reconcile quarantines files): a second daemon here is refused.
  auto root_lock = RootLock::acquire(root);
  if (!root_lock) {
    spdlog::error("{}", root_lock.error().message);
    return root_lock.error().code == ErrorCode::Claimed ? 4 : 1;
  }

  const CatalogLocation where{root, catalog_url};
  auto catalog = open_catalog(where);
  if (!catalog) {
    spdlog::error("{}", catalog.error().message);
    return catalog.error().code == ErrorCode::BadInput ? 2 : 3;
  }
  spdlog::info("catalogue: {}", where.describe());
  auto report = reconcile_dataset(*catalog);
  if (!report) {
    spdlog::error("reconcile: {}", report.error().message);
    return 1;
  }
  for (const auto& q : report->quarantined)
    spdlog::warn("quarantined {} -> {} (a file without a catalogue row)", q, report->quarantine_dir);
  for (const auto& m : report->missing) spdlog::warn("capture {} is missing on disk; marked 'missing'", m);

  SimRigOptions so;
  if (std::sscanf(size.c_str(), "%dx%d", &so.width, &so.height) != 2 || so.width < 128 || so.height < 128) {
    spdlog::error("--sim-size wants WxH, got '{}'", size);
    return 2;
  }
  so.seed = seed;
  so.faults = sim_faults;
  so.capture_ms = capture_ms;
  // The sim camera's world survives a restart like the session does: a fault fires once per dataset.
  so.state_file = std::filesystem::path(root) / ".sim" / "camera.txt";
  auto rig = make_rig(sim ? "sim" : camera_spec, plate_spec, so);
  if (!rig) {
    spdlog::error("{}", rig.error().message);
    return rig.error().code == ErrorCode::BadInput ? 2 : 1;
  }
  if (rig->plate) {
    if (auto s = rig->plate->open(); !s) {
      spdlog::error("plate: {}", s.error().message);
      return s.error().code == ErrorCode::NotFound ? 3 : 4;
    }
    if (auto i = rig->plate->info(); i)
      spdlog::info("plate {} {}: LEDs {}x{}, pitch {} mm", i->model, i->serial, i->led_columns, i->led_rows,
                   i->led_pitch_mm);
    (void)rig->plate->set_source(-1, 0);  // every source off: capture sessions shoot the scene, not the plate
  }

  JsonLineServer* server_ptr = nullptr;
  std::atomic<HttpServer*> http_ptr{nullptr};
  EngineHost host(*catalog, *rig, [&](const nlohmann::json& event) {
    const std::string kind = event.value("event", "");
    if (kind == "state")
      spdlog::info("{} {} {}", event.value("mode", ""), event.value("state", ""),
                   event.contains("prompt") && event["prompt"].is_object() ? event["prompt"].value("text", "")
                                                                           : event.value("fault", ""));
    if (kind == "shot") spdlog::info("shot {}", event["shot"].dump());
    if (kind == "calibration_frame") spdlog::info("calibration frame {}", event["frame"].dump());
    if (kind == "calibration_done") spdlog::info("calibration done {}", event["result"].dump());
    if (server_ptr) server_ptr->broadcast(event);      // any thread: queued for the socket thread
    if (auto* h = http_ptr.load()) h->publish(event);  // queued for the page's event streams
  });
  if (auto s = host.restore(); !s) {
    spdlog::error("cannot resume the open session: {}", s.error().message);
    return 1;
  }
  if (const auto st = host.status(); st.value("state", "idle") != "idle")
    spdlog::info("resumed {} session {} in state {}", st.value("mode", ""), st["session_id"].dump(),
                 st.value("state", ""));

  auto server = JsonLineServer::listen(socket, [&](const std::string& method, const nlohmann::json& params,
                                                   bool& subscribe, JsonLineServer::Respond later) {
    return handle_request(host, method, params, subscribe, std::move(later));
  });
  if (!server) {
    spdlog::error("{}", server.error().message);
    return server.error().code == ErrorCode::Claimed ? 4 : 1;
  }
  if (allowed_gid) {
    if (auto s = server->allow_group(*allowed_gid); !s) {
      spdlog::error("--allow-group: {}", s.error().message);
      return 1;
    }
  }
  server_ptr = &*server;
  std::unique_ptr<HttpServer> http_server;
  if (!http.empty()) {
    auto started = HttpServer::start(http_options, [&](const std::string& method, const nlohmann::json& params,
                                                       bool& subscribe, JsonLineServer::Respond later) {
      return handle_request(host, method, params, subscribe, std::move(later));
    });
    if (!started) {
      spdlog::error("--http: {}", started.error().message);
      return 1;
    }
    http_server = std::move(*started);
    http_ptr = http_server.get();
    if (!is_loopback_host(http_options.host))
      spdlog::warn(
          "the operator page is served on {}:{}, beyond this machine: anyone on that network with the token can drive "
          "the rig, "
          "and the token travels in plain HTTP",
          http_options.host, http_server->port());
    if (http_server->token_file() != http_options.token_file)
      spdlog::warn(
          "{} belongs to someone else and cannot be replaced (a shared directory?): the token is in {} instead",
          http_options.token_file.string(), http_server->token_file().string());
    spdlog::info("operator page: {} (token also in {})", http_server->url(), http_server->token_file().string());
    std::printf("open the operator page: %s\n", http_server->url().c_str());
    std::fflush(stdout);
  }
  {
    // SIGTERM / SIGINT reach this thread only: a device call on the worker is never cut by EINTR (which
    // would suspend the session on a clean shutdown). The worker and its threads inherit the mask.
    sigset_t block;
    sigemptyset(&block);
    sigaddset(&block, SIGTERM);
    sigaddset(&block, SIGINT);
    pthread_sigmask(SIG_BLOCK, &block, nullptr);
    host.start();  // the engine's worker: devices and analysis never run on this thread
    pthread_sigmask(SIG_UNBLOCK, &block, nullptr);
  }
  std::signal(SIGPIPE, SIG_IGN);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: poll() returns at once
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);

  spdlog::info("serving {} on {} ({})", root, socket, rig->description);
  notify("READY=1");
  while (!g_stop) server->poll_once(250);
  notify("STOPPING=1");
  host.stop();  // a step in progress is interrupted and commits nothing
  http_ptr = nullptr;
  if (http_server) http_server->stop();
  server->poll_once(0);
  server_ptr = nullptr;
  spdlog::info("shutting down (state {}); an open session or run resumes on the next start",
               host.status().value("state", "?"));
  return 0;
}
