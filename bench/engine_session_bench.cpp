#include "bench/engine_session_bench.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "bench/ptpip_sim_process.h"
#include "compose/backends.h"
#include "daemon/capture/shot_recorder.h"
#include "daemon/engine/session_start.h"
#include "drivers/core/image_io.h"
#include "drivers/gphoto2/gphoto2_camera.h"

namespace flarerig::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// The camera's own pace: trigger, wait, download, fsync + hash; nothing decoded, nothing checked.
double camera_ms_per_shot(const std::string& port, const fs::path& root, int shots) {
  GPhoto2Camera cam(port);
  if (!cam.open() || !cam.lock({400, 0.01, 8, 35, "daylight"})) return -1;
  cam.set_decode(false);
  const auto t = Clock::now();
  for (int i = 0; i < shots; ++i)
    if (!take_durable_shot(cam, root, fmt::format("own-{:03d}", i))) return -1;
  const double ms = ms_since(t) / shots;
  cam.close();
  return ms;
}

// flarerig's session: GT, then `shots` flare shots of one degradation, through the engine core.
double session_ms_per_shot(const std::string& port, const fs::path& root, int shots, double* check_ms) {
  auto catalog = Catalog::open(root);
  if (!catalog) return -1;
  Rig rig;
  rig.camera = std::make_unique<GPhoto2Camera>(port);
  rig.lens = std::make_unique<ManualLensOperator>();
  EngineCore core(*catalog);
  SessionPlan plan;
  plan.operator_name = "bench";
  plan.degradations = 1;
  plan.shots = shots;
  plan.requested.iso = 400;
  if (!start_capture(core, *catalog, rig, plan) || !core.answer("confirm", nlohmann::json::object()) ||
      !core.answer("confirm", nlohmann::json::object()))
    return -1;
  while (core.wants_work()) core.step();  // the GT
  if (!core.answer("confirm", {{"degradation", "oil"}})) return -1;
  const auto t = Clock::now();
  while (core.wants_work()) core.step();
  const double ms = ms_since(t) / shots;
  if (core.state() != EngineState::Done) return -1;
  // One check alone, for the table: what the pipeline hides.
  auto path_of = [&](const char* sql) -> std::string {
    auto st = catalog->db().prepare(sql);
    if (!st) return {};
    auto row = st->step();
    return row && *row ? st->column_text(0) : std::string();
  };
  auto gt = load_linear_image(root / path_of("SELECT path FROM capture WHERE kind = 'gt'"));
  auto fl = load_linear_image(root / path_of("SELECT path FROM capture WHERE kind = 'flare' ORDER BY id DESC LIMIT 1"));
  if (gt && fl) {
    const auto tc = Clock::now();
    (void)check_static(gt->linear, fl->linear, {});  // timed only: the verdict is not measured here
    *check_ms = ms_since(tc);
  }
  return ms;
}

// A user's script: a gphoto2 process per shot, then a flarerig check-static process per shot.
double script_ms_per_shot(const std::string& port, const fs::path& dir, int shots) {
  const fs::path flarerig = fs::read_symlink("/proc/self/exe").parent_path() / "flarerig";
  auto shoot = [&](const std::string& name) {
    return std::system(fmt::format("cd '{}' && gphoto2 --port '{}' --camera 'PTP/IP Camera' "
                                   "--capture-image-and-download --force-overwrite "
                                   "--filename '{}' > /dev/null 2>&1",
                                   dir.string(), port, name)
                           .c_str()) == 0;
  };
  if (!shoot("sgt.jpg")) return -1;
  const auto t = Clock::now();
  for (int i = 0; i < shots; ++i) {
    const std::string name = fmt::format("s{:03d}.jpg", i);
    if (!shoot(name)) return -1;
    (void)std::system(  // the exit code is the verdict (0/10/11), not what the script's time measures
        fmt::format("'{}' check-static '{}/sgt.jpg' '{}/{}' > /dev/null 2>&1", flarerig.string(), dir.string(),
                    dir.string(), name)
            .c_str());
  }
  return ms_since(t) / shots;
}

}  // namespace

void engine_session_bench(bool quick) {
  struct Case {
    const char* size;
    int shots;
    const char* label;
  };
  std::vector<Case> cases = {{"1024x683", 6, "0.7 MP JPEG"}};
  if (!quick) cases.push_back({"6000x4000", 5, "24 MP JPEG"});
  std::printf(
      "\n### A capture session's pace (`flarerig_bench --only session`): body with 1 s trigger -> ObjectAdded, 35 MB/s "
      "download\n\n");
  std::printf("| frames | loop | ms per shot | vs the camera's own |\n|---|---|---:|---:|\n");
  for (const auto& c : cases) {
    const fs::path dir = fs::temp_directory_path() / fmt::format("flarerig-session-bench-{}", getpid());
    fs::remove_all(dir);
    fs::create_directories(dir / "home");
    setenv("HOME", (dir / "home").c_str(), 1);
    PtpIpSimProcess sim;
    if (!start_ptpip_sim(sim, c.size, "jpeg", dir, {"--object-added-ms", "1000", "--download-mb-s", "35"})) {
      std::printf("| %s | simulator did not start | | |\n", c.label);
      continue;
    }
    const double own = camera_ms_per_shot(sim.port, dir / "own", c.shots);
    double check = 0;
    const double session = session_ms_per_shot(sim.port, dir / "ds", c.shots, &check);
    const double script = script_ms_per_shot(sim.port, dir, c.shots);
    std::printf("| %s | the camera's own: trigger, wait, download, fsync + hash | %.0f | 1 |\n", c.label, own);
    std::printf(
        "| %s | flarerig session (engine): decode, pipelined static check (%.0f ms alone), catalogue | %.0f | %.2f |\n",
        c.label, check, session, own > 0 ? session / own : 0.0);
    std::printf(
        "| %s | script: gphoto2 --capture-image-and-download + flarerig check-static per shot | %.0f | %.2f |\n",
        c.label, script, own > 0 ? script / own : 0.0);
    fs::remove_all(dir);
  }
}

}  // namespace flarerig::bench
