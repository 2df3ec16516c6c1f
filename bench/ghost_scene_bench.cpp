// Issue #28: the joint ghost model on whole textured night frames (the sim's city scene, and the
// independent generator's frames), with and without a GT; and the ghost flow of Fig. 7b measured by the
// analysis on a multi-view sim sequence.
#include "bench/ghost_bench.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "daemon/analysis/ghost_analysis.h"
#include "daemon/analysis/ghost_overlay.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/multiview_ghosts.h"
#include "daemon/optics/pupil_psf.h"
#include "daemon/optics/renderer.h"
#include "daemon/optics/sensor.h"
#include "daemon/optics/slider_scene.h"
#include "tests/support/ghost_frames.h"
#include "tests/support/independent_frames.h"

namespace flarerig::bench {
namespace {

struct Tally {
  int frames = 0, kb = 0, fb = 0, kf = 0, ff = 0, reported = 0, correct = 0, points = 0, weak = 0, within_3_sigma = 0;
  std::vector<double> errors, sigmas;
  double ms = 0;
  void add(const testing::GhostScore& s) {
    ++frames;
    kb += s.known_bright, fb += s.found_bright, kf += s.known_faint, ff += s.found_faint;
    reported += s.reported, correct += s.correct, weak += s.weak ? 1 : 0, ms += s.ms;
    if (s.point) {
      ++points;
      errors.push_back(s.centre_error_px);
      sigmas.push_back(s.centre_sigma_px);
      within_3_sigma += s.centre_error_px <= 3 * s.centre_sigma_px ? 1 : 0;
    }
  }
};

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

std::string ratio(int a, int b) {
  char buf[48];
  if (b == 0) return "-";
  std::snprintf(buf, sizeof buf, "%d/%d = %.2f", a, b, static_cast<double>(a) / b);
  return buf;
}

void print_header(const char* first) {
  std::printf(
      "| input | %s | frames | recall >= 1 %% | recall 0.3-1 %% | precision | centre a point | median / worst centre "
      "error px | median sigma px | error <= 3 sigma | weak | ms/frame |\n",
      first);
  std::printf("|---|---|---:|---|---|---|---:|---|---:|---:|---:|---:|\n");
}

void print_row(const std::string& input, const std::string& what, const Tally& t) {
  const double worst = t.errors.empty() ? NAN : *std::max_element(t.errors.begin(), t.errors.end());
  std::printf("| %s | %s | %d | %s | %s | %s | %d | %.2f / %.2f | %.2f | %d/%d | %d | %.0f |\n", input.c_str(),
              what.c_str(), t.frames, ratio(t.fb, t.kb).c_str(), ratio(t.ff, t.kf).c_str(),
              ratio(t.correct, t.reported).c_str(), t.points, median(t.errors), worst, median(t.sigmas),
              t.within_3_sigma, t.points, t.weak, t.frames ? t.ms / t.frames : 0.0);
}

}  // namespace

namespace {

void dump_case(const std::string& dir, const std::string& stem, const testing::KnownFrame& f, const GhostAnalysis& a,
               const testing::GhostScore& s) {
  std::filesystem::create_directories(dir);
  const auto base = std::filesystem::path(dir) / stem;
  (void)write_png16(base.string() + "-gt.png", f.ghost_free);  // a look only: the table does not depend on it
  (void)write_png16(base.string() + "-flare.png", f.image);    // a look only
  (void)cv::imwrite(base.string() + "-overlay.png", render_ghost_overlay(f.image, a));  // a look only
  if (!f.ghost_free.empty()) {  // the pair's flare layer, 10x (what the pair analysis searches)
    const cv::Mat layer = cv::max(to_luminance(f.image) - to_luminance(f.ghost_free), 0.0) * 10.0;
    (void)write_png8_srgb(base.string() + "-layer.png", cv::min(layer, 1.0));  // a look only
  }
  nlohmann::json truth = nlohmann::json::array();
  for (const auto& g : f.ghosts)
    truth.push_back({{"x", g.at.x},
                     {"y", g.at.y},
                     {"source", g.source},
                     {"k", g.k},
                     {"radius", g.radius_px},
                     {"level", g.level},
                     {"visible", g.visible}});
  nlohmann::json j = {{"analysis", to_json(a)},
                      {"truth", {{"centre", {{"x", f.centre.x}, {"y", f.centre.y}}}, {"ghosts", truth}}},
                      {"score",
                       {{"found_bright", s.found_bright},
                        {"known_bright", s.known_bright},
                        {"reported", s.reported},
                        {"correct", s.correct},
                        {"centre_error_px", s.centre_error_px}}}};
  std::ofstream(base.string() + ".json") << j.dump(2) << "\n";
}

}  // namespace

namespace {

// The candidate stage alone, beside OpenCV's own blob detector: how many of a pair's visible ghosts of
// >= 1 % of white have a candidate within half their radius, and how many candidates a frame yields.
struct CandidateTally {
  int known = 0, hit = 0, frames = 0;
  long candidates = 0;
  double ms = 0;
  void add(const testing::KnownFrame& f, const std::vector<cv::Point2d>& at, double elapsed_ms) {
    ++frames;
    candidates += static_cast<long>(at.size());
    ms += elapsed_ms;
    for (const auto& g : f.ghosts) {
      if (!g.visible || g.level < 0.01) continue;
      ++known;
      for (const auto& c : at)
        if (cv::norm(c - g.at) < 0.5 * g.radius_px) {
          ++hit;
          break;
        }
    }
  }
};

// cv::SimpleBlobDetector on the pair's layer max(flare - GT, 0) on a square-root tone (a quarter of white
// fills the 8 bits, as the analysis' own median stage does), bright blobs of 3-80 px radius.
std::vector<cv::Point2d> opencv_blobs(const testing::KnownFrame& f) {
  const cv::Mat layer = cv::max(to_luminance(f.image) - to_luminance(f.ghost_free), 0.0);
  cv::Mat tone, eight;
  cv::sqrt(layer * 4.0, tone);
  tone.convertTo(eight, CV_8U, 255.0);
  cv::SimpleBlobDetector::Params p;
  p.filterByColor = true;
  p.blobColor = 255;
  p.minThreshold = 10;
  p.maxThreshold = 220;
  p.thresholdStep = 10;
  p.filterByArea = true;
  p.minArea = static_cast<float>(CV_PI * 3 * 3);
  p.maxArea = static_cast<float>(CV_PI * 80 * 80);
  p.filterByCircularity = false;
  p.filterByInertia = false;
  p.filterByConvexity = false;
  std::vector<cv::KeyPoint> kp;
  cv::SimpleBlobDetector::create(p)->detect(eight, kp);
  std::vector<cv::Point2d> out;
  for (const auto& k : kp) out.push_back({k.pt.x, k.pt.y});
  return out;
}

}  // namespace

void ghost_scene_bench(int frames_per_cell, const std::string& dump_dir, bool plain_layer) {
  GhostAnalysisOptions pair_options;
  pair_options.noise_whitened_pair = !plain_layer;
  struct Config {
    const char* name;
    int sources;
    bool collinear;
  };
  const Config configs[] = {{"1", 1, false},
                            {"2", 2, false},
                            {"2 near-collinear", 2, true},
                            {"3", 3, false},
                            {"4 (2 near-collinear)", 4, true},
                            {"6", 6, false}};
  const double levels[] = {0.003, 0.01, 0.03, 0.1};
  for (const char* generator : {"sim", "independent"}) {
    const bool sim = std::string(generator) == "sim";
    std::map<std::string, Tally> by_config, by_level;
    CandidateTally ours, opencv;
    std::uint64_t seed = sim ? 2800 : 3800;
    for (const auto& cfg : configs)
      for (double level : levels)
        for (int rep = 0; rep < frames_per_cell; ++rep) {
          ++seed;
          const cv::Point2d decentre(static_cast<double>(seed * 37 % 70) - 35,
                                     static_cast<double>(seed * 53 % 50) - 25);
          testing::KnownFrame f;
          if (sim) {
            testing::SimGhostSceneSpec spec;
            spec.seed = seed;
            spec.sources = cfg.sources;
            spec.near_collinear = cfg.collinear;
            spec.ghost_level = level;
            spec.decentre = decentre;
            f = testing::make_sim_ghost_scene(spec);
          } else {
            f = testing::known_frame_of(independent::make_ghost_frame(
                testing::independent_spec(seed, cfg.sources, cfg.collinear, level, decentre)));
          }
          char lv[32];
          std::snprintf(lv, sizeof lv, "%.1f %%", 100 * level);
          if (auto a = analyze_ghosts_pair(f.ghost_free, f.image, pair_options)) {
            const auto s = testing::score_ghosts(f, *a);
            if (!dump_dir.empty())
              dump_case(dump_dir,
                        std::string(generator) + "-pair-s" + std::to_string(cfg.sources) + (cfg.collinear ? "c" : "") +
                            "-l" + std::to_string(int(1000 * level)) + "-" + std::to_string(seed),
                        f, *a, s);
            by_config[std::string("pair|") + cfg.name].add(s);
            std::vector<cv::Point2d> at;
            for (const auto& c : a->candidates) at.push_back({c.x_px, c.y_px});
            ours.add(f, at, a->elapsed_ms);
            const auto t0 = std::chrono::steady_clock::now();
            const auto blobs = opencv_blobs(f);
            opencv.add(f, blobs,
                       std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
            if (cfg.sources >= 2) by_level[std::string("pair|") + lv].add(s);
          }
          if (auto a = analyze_ghosts_image(f.image)) {
            const auto s = testing::score_ghosts(f, *a);
            by_config[std::string("single frame|") + cfg.name].add(s);
            if (cfg.sources >= 2) by_level[std::string("single frame|") + lv].add(s);
          }
        }
    if (sim)
      std::printf(
          "\n### #28: the joint model on whole textured night frames of the sim (1024x683 city scene, windows 25-90 %% "
          "of white, 3 ghost families, centre decentred by up to 35 px; %d frame(s) per sources x level cell, levels "
          "0.3 / 1 / 3 / 10 %% of white = each family's mean luminance over its disc)\n\n",
          frames_per_cell);
    else
      std::printf(
          "\n### #28: the same on the independent generator's frames (tests/support/independent_frames.h: its own "
          "city, sensor, flare; ratios 0.35 / 0.8 / 1.4, polygonal tinted ghosts; level = the ghosts' peak in the "
          "brightest channel)\n\n");
    print_header("sources");
    for (const char* input : {"pair", "single frame"})
      for (const auto& cfg : configs) print_row(input, cfg.name, by_config[std::string(input) + "|" + cfg.name]);
    std::printf(
        "\nThe candidate stage on the same pairs, beside OpenCV's blob detector (cv::SimpleBlobDetector on the "
        "layer max(flare - GT, 0), square-root tone, bright blobs of 3-80 px radius): visible ghosts >= 1 %% of white "
        "with a candidate within half their radius, and candidates per frame (flarerig's: %s; its time is the whole "
        "analysis)\n\n| detector | ghosts with a candidate | candidates per frame | ms/frame |\n|---|---|---:|---:|\n",
        plain_layer ? "plain layer" : "noise-whitened search");
    for (const auto& [name, t] : {std::pair<const char*, const CandidateTally&>{"flarerig", ours},
                                  std::pair<const char*, const CandidateTally&>{"cv::SimpleBlobDetector", opencv}})
      std::printf("| %s | %s | %.0f | %.0f |\n", name, ratio(t.hit, t.known).c_str(),
                  t.frames ? static_cast<double>(t.candidates) / t.frames : 0.0, t.frames ? t.ms / t.frames : 0.0);
    std::printf("\nThe same frames with >= 2 sources, by ghost level:\n\n");
    print_header("ghost level");
    for (const char* input : {"pair", "single frame"})
      for (double level : levels) {
        char lv[32];
        std::snprintf(lv, sizeof lv, "%.1f %%", 100 * level);
        print_row(input, lv, by_level[std::string(input) + "|" + lv]);
      }
  }
}

// Fig. 7b from the analysis itself: V views of the slider scene (near lamps at 6 m, the skyline at
// 300 m), each view's pair analysed; a ghost's displacement from view 0 against -k x its source's.
void ghost_flow_bench() {
  optics::SceneOptions so;
  so.seed = 5;
  so.light_sources = 5;
  so.source_flux = 6e4;
  optics::SimWorld world = optics::make_slider_scene(so, {300, 6, 2, 400});
  world.ghost_centre_offset = {22, -15};
  world.lens = *optics::lens_preset("clean", 5);
  const optics::PsfSet psf = optics::make_psf_set(world.lens, {});
  const ExposureSettings es{400, 0.25, 8.0, 35.0, "daylight"};
  const int views = 5;
  const double step_mm = 40;
  struct View {
    std::vector<cv::Point2d> truth_sources;
    GhostAnalysis a;
  };
  std::vector<View> seq;
  for (int v = 0; v < views; ++v) {
    optics::SimWorld w = world;
    w.slider_mm = v * step_mm;
    optics::SimWorld bare = w;
    bare.ghosts.clear();
    const cv::Mat image = optics::expose(optics::render_splat(w, psf, {}), es, {}, 700 + v);
    const cv::Mat ghost_free = optics::expose(optics::render_splat(bare, psf, {}), es, {}, 800 + v);
    View view;
    for (const auto& s : w.sources)
      view.truth_sources.push_back(cv::Point2d{s.x, s.y} + optics::parallax_px(w, s.depth_m));
    auto a = analyze_ghosts_pair(ghost_free, image);
    if (!a) return;
    view.a = *a;
    seq.push_back(std::move(view));
  }
  auto truth_of = [&](const View& v, int detected) {
    const cv::Point2d p(v.a.sources[static_cast<size_t>(detected)].x_px,
                        v.a.sources[static_cast<size_t>(detected)].y_px);
    for (size_t i = 0; i < v.truth_sources.size(); ++i)
      if (cv::norm(v.truth_sources[i] - p) < 4) return static_cast<int>(i);
    return -1;
  };
  std::printf(
      "\n### #28 part 5: ghost flow (Fig. 7b) measured by `ghosts analyze --pair` on a 5-view slider sequence "
      "(1024x683, 40 mm steps, lamps at 6 m and a skyline at 300 m)\n\n");
  std::printf(
      "Each ghost's displacement from view 0 against -k x its source's (both as the analysis found them; k the "
      "family's fitted ratio in that view).\n\n");
  std::printf(
      "| view | slider mm | source (depth) | family k | source dx px | ghost dx px | -k x source dx | ghost dy px | -k "
      "x source dy | miss px |\n|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|\n");
  double far_sq = 0, near_sq = 0;
  int far_n = 0, near_n = 0;
  for (int v = 1; v < views; ++v) {
    const View& v0 = seq[0];
    const View& vv = seq[static_cast<size_t>(v)];
    for (const auto& g : vv.a.fit.ghosts) {
      const int ts = truth_of(vv, g.source);
      if (ts < 0 || g.family < 0) continue;
      const double k = vv.a.fit.families[static_cast<size_t>(g.family)].k;
      for (const auto& g0 : v0.a.fit.ghosts) {
        if (g0.family < 0 || truth_of(v0, g0.source) != ts) continue;
        if (std::abs(v0.a.fit.families[static_cast<size_t>(g0.family)].k - k) > 0.05 * std::max(0.2, std::abs(k)))
          continue;
        const auto& c = vv.a.candidates[static_cast<size_t>(g.candidate)];
        const auto& c0 = v0.a.candidates[static_cast<size_t>(g0.candidate)];
        const auto& s = vv.a.sources[static_cast<size_t>(g.source)];
        const auto& s0 = v0.a.sources[static_cast<size_t>(g0.source)];
        const cv::Point2d ds(s.x_px - s0.x_px, s.y_px - s0.y_px), dg(c.x_px - c0.x_px, c.y_px - c0.y_px);
        const double miss = cv::norm(dg + k * ds);
        const double depth = world.sources[static_cast<size_t>(ts)].depth_m;
        if (depth < 100) {
          near_sq += miss * miss, ++near_n;
          std::printf("| %d | %.0f | %d (%.0f m) | %+.3f | %+.2f | %+.2f | %+.2f | %+.2f | %+.2f | %.2f |\n", v,
                      v * step_mm, ts, depth, k, ds.x, dg.x, -k * ds.x, dg.y, -k * ds.y, miss);
        } else {
          far_sq += miss * miss, ++far_n;
        }
        break;
      }
    }
  }
  std::printf(
      "\nNear lamps (6 m): %d ghost displacements, rms miss %.2f px. Skyline sources (300 m, 0.13 px per view): %d, "
      "rms miss %.2f px.\n",
      near_n, near_n ? std::sqrt(near_sq / near_n) : 0.0, far_n, far_n ? std::sqrt(far_sq / far_n) : 0.0);
}

}  // namespace flarerig::bench
