#include "bench/synth_bench.h"

#include <cstdio>
#include <filesystem>
#include <string>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "compose/backends.h"
#include "daemon/engine/scripted_session.h"
#include "daemon/synth/synth_run.h"

namespace flarerig::bench {
namespace fs = std::filesystem;
namespace {

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("flarerig_synth_bench_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Night-like backgrounds: dark smooth noise with a few bright windows, 8-bit, 640x560.
fs::path make_backgrounds(int count) {
  const fs::path d = scratch("bg");
  for (int i = 0; i < count; ++i) {
    cv::Mat img(560, 640, CV_8UC3);
    cv::randu(img, 0, 70);
    cv::GaussianBlur(img, img, cv::Size(), 3);
    cv::RNG rng(static_cast<std::uint64_t>(i) + 1);
    for (int k = 0; k < 40; ++k)
      cv::rectangle(img, cv::Rect(rng.uniform(0, 620), rng.uniform(0, 540), 8, 12),
                    cv::Scalar::all(rng.uniform(80, 200)), cv::FILLED);
    cv::imwrite((d / ("bg_" + std::to_string(i) + ".png")).string(), img);
  }
  return d;
}

// A Flare7K-layout folder: `count` scattering templates (side x side, 8-bit) and 8 reflective strips.
fs::path make_flare7k(int count, int side) {
  const fs::path d = scratch("f7k_" + std::to_string(count));
  fs::create_directories(d / "Scattering_Flare" / "Compound_Flare");
  fs::create_directories(d / "Scattering_Flare" / "Light_Source");
  fs::create_directories(d / "Reflective_Flare");
  for (int i = 0; i < count; ++i) {
    cv::RNG rng(static_cast<std::uint64_t>(i) + 7);
    cv::Mat glow(side, side, CV_8UC3, cv::Scalar::all(0)), light = glow.clone();
    const cv::Point c(side / 2, side / 2);
    cv::circle(glow, c, side / 5 + rng.uniform(0, side / 8),
               cv::Scalar(rng.uniform(40, 90), rng.uniform(50, 100), rng.uniform(60, 120)), -1);
    cv::GaussianBlur(glow, glow, cv::Size(), side / 16.0);
    for (int k = 0; k < 6; ++k) {
      const double a = rng.uniform(0.0, CV_PI);
      const cv::Point e(static_cast<int>(side / 2.2 * std::cos(a)), static_cast<int>(side / 2.2 * std::sin(a)));
      cv::line(glow, c - e, c + e, cv::Scalar::all(rng.uniform(40, 110)), 1, cv::LINE_AA);
    }
    cv::circle(light, c, 5, cv::Scalar::all(255), -1, cv::LINE_AA);
    const std::string name = "f_" + std::to_string(i) + ".png";
    cv::imwrite((d / "Scattering_Flare" / "Compound_Flare" / name).string(), cv::max(glow, light));
    cv::imwrite((d / "Scattering_Flare" / "Light_Source" / name).string(), light);
  }
  for (int i = 0; i < 8; ++i) {
    cv::Mat strip(160, 900, CV_8UC3, cv::Scalar::all(0));
    for (int k = 0; k < 4; ++k)
      cv::circle(strip, {120 + 200 * k, 80}, 12 + 6 * ((i + k) % 4), cv::Scalar(60 + 20 * k, 120, 90 + 10 * i), -1,
                 cv::LINE_AA);
    cv::GaussianBlur(strip, strip, cv::Size(), 2.5);
    cv::imwrite((d / "Reflective_Flare" / ("g_" + std::to_string(i) + ".png")).string(), strip);
  }
  return d;
}

// A dataset root for --backgrounds catalog:ROOT: the scripted operator on the sim rig at 640x560
// (`scenes` scenes, one oil shot each), so its GTs are 16-bit linear PNGs of the size the folder's are.
fs::path make_catalog_root(int scenes) {
  const fs::path root = scratch("catalog");
  auto cat = Catalog::open(root);
  if (!cat) return {};
  SimRigOptions so;
  so.width = 640;
  so.height = 560;
  so.plate = false;
  auto rig = make_sim_rig(so);
  if (!rig) return {};
  ScriptedPlan plan;
  plan.scenes = scenes;
  plan.degradations = {"oil"};
  plan.shots_per_degradation = 1;
  plan.operator_name = "bench";
  if (!run_scripted_session(*cat, *rig, plan)) return {};
  return root;
}

synth::SynthOptions options(const fs::path& bg, const std::string& templates, synth::Variant v, int count,
                            const fs::path& out) {
  synth::SynthOptions o;
  o.backgrounds = bg;
  o.scattering = o.reflective = templates;
  o.variant = v;
  o.count = count;
  o.seed = 9;
  o.out = out;
  o.progress = false;
  return o;
}

void rate_table(const fs::path& bg, const std::string& templates, const char* label, int count, bool isp) {
  std::printf("\n### %s, %d pairs per variant%s\n\n", label, count, isp ? ", --isp" : "");
  std::printf(
      "| variant | pairs/s | total s | decode bg s | templates s | compose s | encode+write s | I/O floor s | total / "
      "floor |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (auto v :
       {synth::Variant::Base, synth::Variant::R, synth::Variant::Rp, synth::Variant::Mr, synth::Variant::Mrp}) {
    const fs::path out = scratch("out");
    auto o = options(bg, templates, v, count, out);
    o.isp = isp;
    auto r = synth::run_synth(o);
    if (!r) {
      std::printf("| %s | failed: %s |\n", synth::to_string(v).c_str(), r.error().message.c_str());
      continue;
    }
    // The floor: decoding every input (backgrounds, and template files when the source is a folder) and
    // encoding + writing the outputs, timed inside this very run.
    const bool files = templates != "sim";
    const double floor = r->decode_seconds + r->encode_seconds + (files ? r->template_seconds : 0.0);
    std::printf("| %s | %.2f | %.2f | %.2f | %.2f%s | %.2f | %.2f | %.2f | %.2f |\n", synth::to_string(v).c_str(),
                r->written / r->seconds, r->seconds, r->decode_seconds, r->template_seconds,
                files ? " (in floor)" : " (render)", r->compose_seconds, r->encode_seconds, floor, r->seconds / floor);
    std::fflush(stdout);
    fs::remove_all(out);
  }
}

// Peak RSS of a child process that runs one synth over `templates` (forked: the bench's own memory stays out).
long peak_rss_kb(const fs::path& bg, const fs::path& templates, int count, int cache_mb) {
  std::fflush(stdout);
  const pid_t pid = ::fork();
  if (pid == 0) {
    auto o = options(bg, templates.string(), synth::Variant::Mr, count, scratch("mem_out"));
    o.cache_bytes = static_cast<size_t>(cache_mb) << 20;
    auto r = synth::run_synth(o);
    fs::remove_all(o.out);
    ::_exit(r ? 0 : 1);
  }
  int status = 0;
  rusage usage{};
  if (::wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return -1;
  return usage.ru_maxrss;
}

}  // namespace

void synth_bench(bool quick) {
  std::printf("\n## flarerig synth at 512² (pairs/s against the I/O floor of the same run)\n");
  const fs::path bg = make_backgrounds(4);
  const int count = quick ? 8 : 40;
  const fs::path folder = make_flare7k(quick ? 20 : 200, 400);
  rate_table(bg, folder.string(), "Flare7K-layout folder (400² 8-bit templates)", count, false);
  rate_table(bg, "sim", "sim templates (rendered on first use: counted as synthesis)", count, false);
  if (!quick) rate_table(bg, folder.string(), "Flare7K-layout folder", count, true);
  // #14: the same folder templates over the accepted pairs' GTs of a dataset (16-bit linear PNG, hashed,
  // decoded, exposure-normalised per draw: all of it counted in "decode bg").
  if (const fs::path root = make_catalog_root(4); !root.empty()) {
    rate_table("catalog:" + root.string(), folder.string(),
               "catalog:ROOT backgrounds (4 sim GTs, 640x560 16-bit linear) with the Flare7K-layout folder", count,
               false);
    fs::remove_all(root);
  } else {
    std::printf("\n(catalog:ROOT backgrounds: the sim dataset could not be made)\n");
  }

  const int many = quick ? 1000 : 10000;
  std::printf(
      "\n### Peak memory (mr, 300 pairs, --cache-mb 64; forked child's ru_maxrss)\n\n| templates in the folder | peak "
      "RSS MB |\n|---|---|\n");
  for (int n : {100, many}) {
    const fs::path f = make_flare7k(n, 256);
    std::printf("| %d | %.1f |\n", n, static_cast<double>(peak_rss_kb(bg, f, quick ? 60 : 300, 64)) / 1024.0);
    std::fflush(stdout);
    fs::remove_all(f);
  }
  fs::remove_all(bg);
  fs::remove_all(folder);
}

}  // namespace flarerig::bench
