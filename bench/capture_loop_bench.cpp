#include "bench/bench_must.h"
#include "bench/capture_loop_bench.h"
#include "bench/ptpip_sim_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>

#include <fmt/format.h>

#include "daemon/analysis/static_check.h"
#include "daemon/capture/shot_recorder.h"
#include "daemon/catalog/catalog.h"
#include "drivers/core/image_io.h"
#include "drivers/gphoto2/gphoto2_camera.h"

namespace flarerig::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) / 1e6;
}

struct Split {
  double trigger = 0, events = 0, download = 0, decode = 0, durable = 0, catalogue = 0, analysis = 0, cpu = 0, wall = 0;
};

}  // namespace

void capture_loop_bench(bool quick) {
  struct Case {
    const char* size;
    const char* format;
    int shots;
    const char* label;
  };
  std::vector<Case> cases = {{"640x427", "tiff", 12, "640x427 16-bit TIFF"}};
  if (!quick) cases.push_back({"6000x4000", "jpeg", 6, "24 MP JPEG"});
  std::printf("\n### Capture loop on the PTP/IP simulator (`flarerig_bench --only capture`)\n\n");
  std::printf("| frames | loop | shots/min | ratio |\n|---|---|---:|---:|\n");
  std::vector<std::pair<std::string, Split>> splits;
  for (const auto& c : cases) {
    const fs::path dir = fs::temp_directory_path() / fmt::format("flarerig-capture-bench-{}", getpid());
    fs::remove_all(dir);
    fs::create_directories(dir / "home");
    setenv("HOME", (dir / "home").c_str(), 1);
    PtpIpSimProcess sim;
    if (!start_ptpip_sim(sim, c.size, c.format, dir)) {
      std::printf("| %s | simulator did not start | | |\n", c.label);
      continue;
    }

    // flarerig: one session, locked once, durable + catalogued; analysis pipelined (or none).
    GPhoto2Camera cam(sim.port);
    if (auto s = cam.open(); !s) {
      std::printf("| %s | open failed: %s | | |\n", c.label, s.error().message.c_str());
      continue;
    }
    ExposureSettings e;
    e.iso = 400;
    e.shutter_s = 0.01;
    e.aperture_f = 8;
    if (auto s = cam.lock(e); !s) {
      std::printf("| %s | lock failed: %s | | |\n", c.label, s.error().message.c_str());
      continue;
    }
    auto catalog = Catalog::open(dir / "ds");
    if (!catalog) continue;
    auto gt = take_durable_shot(cam, catalog->root(), "gt");
    if (!gt) {
      std::printf("| %s | capture failed: %s | | |\n", c.label, gt.error().message.c_str());
      continue;
    }
    const cv::Mat gt_linear = gt->frame.linear;
    // From here on the driver hands frames over undecoded: decoding is analysis, on the second thread.
    cam.set_decode(false);
    auto run = [&](bool analyse, const std::string& prefix, Split& sum, StaticCheckOptions check = {}) -> double {
      std::future<std::pair<double, double>> analysis;
      const auto t_loop = Clock::now();
      for (int i = 0; i < c.shots; ++i) {
        const double cpu0 = thread_cpu_ms();
        const auto t0 = Clock::now();
        auto shot = take_durable_shot(cam, catalog->root(), fmt::format("{}-{:03d}", prefix, i));
        if (!shot) {
          std::printf("| %s | capture %d failed: %s | | |\n", c.label, i, shot.error().message.c_str());
          return -1;
        }
        const double shot_ms = ms_since(t0);
        const auto& tm = cam.last_timings();
        sum.trigger += tm.capture_ms;
        sum.events += tm.events_ms;
        sum.download += tm.download_ms;
        sum.durable += shot_ms - tm.capture_ms - tm.events_ms - tm.download_ms;
        const auto t1 = Clock::now();
        CaptureRow row;
        row.kind = "psf";
        row.seq = i;
        must(commit_shot(*catalog, *shot, row, {}), "commit a shot");
        sum.catalogue += ms_since(t1);
        sum.cpu += thread_cpu_ms() - cpu0;
        if (!analyse) continue;
        if (analysis.valid()) {  // the previous shot's, done while this one was taken
          const auto [dec, chk] = analysis.get();
          sum.decode += dec;
          sum.analysis += chk;
        }
        analysis = std::async(std::launch::async, [&gt_linear, path = shot->frame.path, check] {
          const auto ta = Clock::now();
          auto img = load_linear_image(path);
          const double dec = ms_since(ta);
          const auto tc = Clock::now();
          if (img) (void)check_static(gt_linear, img->linear, check);  // timed only: the verdict is not measured here
          return std::pair{dec, ms_since(tc)};
        });
      }
      if (analysis.valid()) {
        const auto [dec, chk] = analysis.get();
        sum.decode += dec;
        sum.analysis += chk;
      }
      return ms_since(t_loop);
    };
    Split sum, bare, quick_split;
    StaticCheckOptions quick_check;  // the quality knob: coarser upsampling, fewer tiles, scene change still checked
    quick_check.upsample = 20;
    quick_check.max_tiles = 4;
    quick_check.coarse_max_side = 512;
    const double rig_ms = run(true, "flare", sum);
    const double quick_ms = run(true, "quick", quick_split, quick_check);
    const double bare_ms = run(false, "bare", bare);
    if (rig_ms < 0 || bare_ms < 0 || quick_ms < 0) continue;
    cam.close();
    // A user's script: one gphoto2 process per shot.
    const auto t_g = Clock::now();
    int ok = 0;
    for (int i = 0; i < c.shots; ++i) {
      const std::string cmd = fmt::format(
          "cd '{}' && gphoto2 --port '{}' --camera 'PTP/IP Camera' --capture-image-and-download --force-overwrite "
          "--filename 'g{:03d}.%C' > /dev/null 2>&1",
          dir.string(), sim.port, i);
      if (std::system(cmd.c_str()) == 0) ++ok;
    }
    const double g_ms = ms_since(t_g);
    const double quick_rate = c.shots / (quick_ms / 60000.0);
    const double rig_rate = c.shots / (rig_ms / 60000.0), bare_rate = c.shots / (bare_ms / 60000.0),
                 g_rate = ok / (g_ms / 60000.0);
    std::printf(
        "| %s | flarerig: locked once, event-driven, durable + hash + catalogue, static check pipelined | %.0f | %.2f "
        "|\n",
        c.label, rig_rate, g_rate > 0 ? rig_rate / g_rate : 0.0);
    std::printf(
        "| %s | flarerig, quick static check (upsample 20, 4 tiles) pipelined; %.0f ms per check | %.0f | %.2f |\n",
        c.label, quick_split.analysis / c.shots, quick_rate, g_rate > 0 ? quick_rate / g_rate : 0.0);
    std::printf(
        "| %s | flarerig without the static check (what the gphoto2 loop does, plus fsync, hash, catalogue) | %.0f | "
        "%.2f |\n",
        c.label, bare_rate, g_rate > 0 ? bare_rate / g_rate : 0.0);
    std::printf("| %s | `gphoto2 --capture-image-and-download` per shot (%d of %d ok) | %.0f | 1 |\n", c.label, ok,
                c.shots, g_rate);
    const double n = c.shots;
    sum.trigger /= n;
    sum.events /= n;
    sum.download /= n;
    sum.decode /= n;
    sum.durable /= n;
    sum.catalogue /= n;
    sum.analysis /= n;
    sum.cpu /= n;
    sum.wall = rig_ms / n;
    splits.emplace_back(c.label, sum);
    fs::remove_all(dir);
  }
  std::printf(
      "\nPer shot, flarerig's loop (ms; decode + static check run on a second thread while the next shot is "
      "taken):\n\n");
  std::printf(
      "| frames | trigger | events (camera) | download | fsync + rename + hash | catalogue | decode (2nd thread) | "
      "static check (2nd thread) | wall per shot | rig I/O: trigger + download + fsync/hash + catalogue | "
      "capture-thread CPU |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const auto& [label, s] : splits)
    std::printf("| %s | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.0f | %.1f | %.1f |\n", label.c_str(),
                s.trigger, s.events, s.download, s.durable, s.catalogue, s.decode, s.analysis, s.wall,
                s.trigger + s.download + s.durable + s.catalogue, s.cpu);
}

}  // namespace flarerig::bench
