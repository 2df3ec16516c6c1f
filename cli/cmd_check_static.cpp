// `flarerig check-static GT FLARE`: did the camera move or the scene change between the two frames?
#include <cmath>
#include <cstdio>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/commands.h"
#include "daemon/analysis/overlay.h"
#include "daemon/analysis/static_check.h"
#include "daemon/analysis/static_check_input.h"
#include "drivers/core/image_io.h"

namespace flarerig::cli {
namespace {

struct CheckArgs {
  std::string gt, flare, overlay;
  bool json = false;
  StaticCheckOptions options;
};

nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// The noise model the fit weighted by: var = read_variance + gain * signal (image units, 1.0 = white).
nlohmann::json noise_json(const SensorNoise& n) {
  return {{"read_variance", n.read_variance}, {"gain", n.gain}, {"measured", n.measured}};
}

nlohmann::json to_json(const StaticCheckResult& r) {
  nlohmann::json regions = nlohmann::json::array();
  for (const auto& b : r.changed_regions)
    regions.push_back({{"x", b.x}, {"y", b.y}, {"width", b.width}, {"height", b.height}});
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& s : r.gt_sources)
    sources.push_back(
        {{"x", s.x_px}, {"y", s.y_px}, {"area_px", s.area_px}, {"peak", s.peak}, {"saturated", s.saturated}});
  return {{"dx", r.dx},
          {"dy", r.dy},
          {"shift_px", std::hypot(r.dx, r.dy)},
          {"rotation_deg", r.rotation_deg},
          {"confidence", r.confidence},
          {"scene_change", r.scene_change},
          {"changed_fraction", r.changed_fraction},
          {"changed_regions", regions},
          {"settings_match", r.settings_match},
          {"static", r.is_static},
          {"verdict", to_string(r.verdict)},
          {"motion_verdict", to_string(r.motion_verdict)},
          {"sigma_px", r.sigma_px},
          {"sigma_rotation_deg", r.sigma_rotation_deg},
          {"reason", r.reason},
          {"advice", r.advice},
          {"tiles_used", r.tiles_used},
          {"residual_px", r.residual_px},
          {"crb_px", finite_or_null(r.crb_px)},
          {"crb_rotation_deg", finite_or_null(r.crb_rotation_deg)},
          {"search", {{"locked", r.search_locked}, {"significance", r.search_significance}}},
          {"noise", {{"gt", noise_json(r.gt_noise)}, {"flare", noise_json(r.flare_noise)}}},
          {"band", {{"smooth_sigma", r.band_smooth_sigma}, {"highpass_sigma", r.band_highpass_sigma}}},
          {"pixels_used", r.pixels_used},
          {"signal_fraction", r.signal_fraction},
          {"light_sources", sources},
          {"elapsed_ms", r.elapsed_ms}};
}

int run_check(const CheckArgs& a) {
  // Luminance only, as the daemon reads a shot (static_check_input.h): a frame's worth of float luminance
  // each, not three channels of it (a 250 MP pair would otherwise need 6 GB before the check starts).
  auto gt = load_for_static_check(a.gt);
  if (!gt) return report_error(gt.error());
  auto fl = load_for_static_check(a.flare);
  if (!fl) return report_error(fl.error());
  auto r = check_static(gt->linear, fl->linear, a.options);
  if (!r) return report_error(r.error());
  if (!a.overlay.empty()) {
    cv::Mat img = render_static_overlay(gt->linear, fl->linear, *r);
    if (!cv::imwrite(a.overlay, img)) return report_error({ErrorCode::Io, "cannot write overlay " + a.overlay, false});
  }
  if (a.json) {
    std::printf("%s\n", to_json(*r).dump(2).c_str());
  } else {
    const char* verdict = r->verdict == StaticVerdict::Static  ? "STATIC"
                          : r->verdict == StaticVerdict::Moved ? "MOVED"
                                                               : "UNDETERMINED";
    std::printf("%s  dx %+.3f px  dy %+.3f px  sigma %.3f px  rotation %+.4f deg  scene change %s  (%.0f ms)\n",
                verdict, r->dx, r->dy, r->sigma_px, r->rotation_deg, r->scene_change ? "yes" : "no", r->elapsed_ms);
    if (!r->is_static) std::printf("  why: %s\n", r->reason.c_str());
    if (!r->advice.empty()) std::printf("  what to do: %s\n", r->advice.c_str());
    std::printf("  %zu light sources in the GT; %d of %zu blocks agree (%.2f MP used), bound %s px (Cramer-Rao)\n",
                r->gt_sources.size(), r->tiles_used, r->tiles.size(), r->pixels_used / 1e6,
                std::isfinite(r->crb_px) ? fmt::format("{:.4f}", r->crb_px).c_str() : "none");
  }
  return r->verdict == StaticVerdict::Static ? 0 : r->verdict == StaticVerdict::Moved ? 10 : 11;
}

}  // namespace

void add_check_static_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<CheckArgs>();
  auto* c =
      app.add_subcommand("check-static",
                         "Check that a flare shot stayed static against its GT: camera motion (sub-pixel shift and\n"
                         "rotation) with its standard error sigma, scene change outside the flare, and a verdict:\n"
                         "static when |shift| + k*sigma is below the limit, moved when |shift| - k*sigma is above it\n"
                         "(or the scene / exposure settings changed), undetermined otherwise (with what to do).\n"
                         "Exit 0 static, 10 moved, 11 undetermined; 2/3 bad input.");
  c->add_option("GT", a->gt, "Ground-truth frame (PNG/TIFF/JPEG, 8/16-bit, or camera RAW)")->required();
  c->add_option("FLARE", a->flare, "Flare frame of the same scene")->required();
  c->add_flag("--json", a->json,
              "Print one JSON object (verdict, dx, dy, sigma_px, rotation_deg, scene_change, reason, advice, ...)");
  c->add_option("--overlay", a->overlay, "Write a PNG showing the aligned difference, flare region and scene changes");
  c->add_option("--max-shift", a->options.max_shift_px, "Largest shift still called static, px")->capture_default_str();
  c->add_option("--max-rotation", a->options.max_rotation_deg, "Largest rotation still called static, deg")
      ->capture_default_str();
  c->add_option("--k-sigma", a->options.k_sigma, "Standard errors between the shift and the limit for a sure verdict")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  c->add_option("--min-confidence", a->options.min_confidence,
                "Ignored (the verdict uses sigma now); kept for old scripts")
      ->group("");
  c->add_option(
       "--max-pixels", a->options.max_pixels,
       "Pixels the full-resolution fit reads at most, an even subset of its blocks above it (0 = all; quality knob:\n"
       "the statistical sigma grows as 1/sqrt(pixels), the time with them)")
      ->capture_default_str()
      ->check(CLI::Range(0LL, 1'000'000'000LL));
  c->add_option("--block-size", a->options.block_size,
                "Block side in px of the fit (its robustness and covariance unit; 0 = automatic)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1024));
  c->add_flag("!--no-night-bands", a->options.night_bands,
              "Fit the fine band only (by default wider bands are fitted too when noise limits it)");
  // Kept so old scripts still run: the pooled fit has no DFT grid or tile count.
  c->add_option("--upsample", a->options.upsample, "Ignored (kept for old scripts)")->group("");
  c->add_option("--tiles", a->options.max_tiles, "Ignored (kept for old scripts)")->group("");
  c->add_option("--tile-size", a->options.tile_size, "Ignored (kept for old scripts); see --block-size")->group("");
  c->callback([&action, a] { action = [a] { return run_check(*a); }; });
}

}  // namespace flarerig::cli
