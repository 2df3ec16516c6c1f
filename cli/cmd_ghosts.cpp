// `flarerig ghosts analyze`: reflective ghosts of a frame or of a pair's flare layer — the light
// sources, each ghost's source, ratio k and distance from its source-centre line, the fitted optical
// centre and a centrosymmetry score; stored per capture when the frame comes from the catalogue.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/commands.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/analysis/ghost_analysis.h"
#include "daemon/analysis/ghost_overlay.h"
#include "daemon/catalog/ghost_store.h"
#include "daemon/catalog/queries.h"
#include "drivers/core/image_io.h"

namespace flarerig::cli {
namespace {

struct GhostArgs {
  std::string image, root, overlay;
  std::int64_t pair = 0, capture = 0;
  bool json = false, no_store = false, strict = false;
  GhostAnalysisOptions options;
};

void print_text(const GhostAnalysis& a) {
  const auto& f = a.fit;
  std::printf(
      "%zu light source(s) (%zu bright enough for ghosts), %zu ghost candidate(s) (%d sharp-edged scene blobs set "
      "aside), %zu ghost(s) (%s, %.0f ms)\n",
      a.sources.size(), a.ghost_sources.size(), a.candidates.size(), a.scene_blobs, f.ghosts.size(),
      a.mode == "pair" ? "flare layer of the pair" : "whole frame", a.elapsed_ms);
  const double mx = (a.size.width - 1) / 2.0, my = (a.size.height - 1) / 2.0;
  if (f.constraint == CentreConstraint::Point)
    std::printf(
        "optical centre (%.1f, %.1f) px +- %.2f px (1-sigma, largest axis): %+.1f %+.1f px from the frame centre; rms "
        "residual %.2f px\n",
        f.centre.x, f.centre.y, f.centre_sigma_px, f.centre.x - mx, f.centre.y - my, f.rms_residual_px);
  else if (f.constraint == CentreConstraint::Line)
    std::printf("optical centre on the line through (%.1f, %.1f) along (%.3f, %.3f)\n", f.centre.x, f.centre.y,
                f.line_direction.x, f.line_direction.y);
  else
    std::printf("no optical centre\n");
  std::printf("explained %d of %d candidates given to the model (%.0f %%), %d unexplained; centrosymmetry %.2f\n",
              f.explained, f.candidates_considered, 100 * f.explained_fraction, f.unexplained, f.centrosymmetry);
  for (size_t i = 0; i < f.families.size(); ++i)
    std::printf("  family F%zu: k %+.4f +- %.4f, %d ghost(s) of %d source(s)\n", i + 1, f.families[i].k,
                f.families[i].sigma_k, f.families[i].ghosts, f.families[i].sources);
  if (!f.ghosts.empty())
    std::printf("  %-6s %-6s %9s %9s %7s %7s %7s %8s %10s\n", "source", "family", "x", "y", "radius", "k", "line px",
                "resid px", "energy");
  for (const auto& g : f.ghosts) {
    const auto& c = a.candidates[static_cast<size_t>(g.candidate)];
    const std::string family = g.family >= 0 ? "F" + std::to_string(g.family + 1) : "-";
    std::printf("  %-6d %-6s %9.1f %9.1f %7.1f %+7.3f %7.2f %8.2f %10.4g\n", g.source, family.c_str(), c.x_px, c.y_px,
                c.radius_px, g.k, g.line_distance_px, g.residual_px, c.energy);
  }
  if (f.weak)
    std::printf("weak fit: %s\n", f.note.empty() ? "see above" : f.note.c_str());
  else if (!f.note.empty())
    std::printf("note: %s\n", f.note.c_str());
}

int run_analyze(const GhostArgs& a) {
  const int inputs = (!a.image.empty() ? 1 : 0) + (a.pair > 0 ? 1 : 0) + (a.capture > 0 ? 1 : 0);
  if (inputs != 1)
    return report_error({ErrorCode::BadInput, "give exactly one of IMAGE, --pair ID or --capture ID", false});
  if ((a.pair > 0 || a.capture > 0) && a.root.empty())
    return report_error({ErrorCode::BadInput, "--pair and --capture need --root (the dataset root)", false});
  std::optional<Catalog> cat;
  if (!a.root.empty() && inputs == 1 && a.image.empty()) {
    if (!std::filesystem::exists(std::filesystem::path(a.root) / Catalog::kFileName))
      return report_error({ErrorCode::NotFound,
                           "no catalogue at " + (std::filesystem::path(a.root) / Catalog::kFileName).string(), false});
    auto opened = a.no_store ? open_catalog_read_only(rig_catalog_at(a.root)) : open_catalog(rig_catalog_at(a.root));
    if (!opened) return report_error(opened.error());
    cat.emplace(std::move(*opened));
  }
  Result<GhostAnalysis> r = fail(ErrorCode::BadInput, "no input");
  cv::Mat shown;
  std::optional<RowId> capture_id, pair_id;
  if (!a.image.empty()) {
    auto img = load_linear_image(a.image);
    if (!img) return report_error(img.error());
    shown = img->linear;
    r = analyze_ghosts_image(img->linear, a.options);
  } else if (a.pair > 0) {
    auto p = show_pair(*cat, a.pair);
    if (!p) return report_error(p.error());
    auto gt = load_linear_image(std::filesystem::path(a.root) / (*p)["gt_path"].get<std::string>());
    if (!gt) return report_error(gt.error());
    auto fl = load_linear_image(std::filesystem::path(a.root) / (*p)["flare_path"].get<std::string>());
    if (!fl) return report_error(fl.error());
    shown = fl->linear;
    r = analyze_ghosts_pair(gt->linear, fl->linear, a.options);
    capture_id = (*p)["flare_capture_id"].get<RowId>();
    pair_id = a.pair;
  } else {
    auto c = show_capture(*cat, a.capture);
    if (!c) return report_error(c.error());
    auto img = load_linear_image(std::filesystem::path(a.root) / (*c)["path"].get<std::string>());
    if (!img) return report_error(img.error());
    shown = img->linear;
    r = analyze_ghosts_image(img->linear, a.options);
    capture_id = a.capture;
  }
  if (!r) return report_error(r.error());
  if (cat && capture_id && !a.no_store)
    if (auto s = store_ghost_analysis(*cat, *capture_id, pair_id, *r); !s) return report_error(s.error());
  if (!a.overlay.empty() && !cv::imwrite(a.overlay, render_ghost_overlay(shown, *r)))
    return report_error({ErrorCode::Io, "cannot write overlay " + a.overlay, false});
  if (a.json) {
    nlohmann::json j = to_json(*r);
    j["capture_id"] = capture_id ? nlohmann::json(*capture_id) : nlohmann::json(nullptr);
    j["stored"] = cat && capture_id && !a.no_store;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    print_text(*r);
    if (cat && capture_id && !a.no_store)
      std::printf("stored as the ghost analysis of capture %lld\n", static_cast<long long>(*capture_id));
  }
  if (a.strict && r->fit.weak) {
    std::fprintf(stderr, "flarerig: weak ghost fit (--strict): %s\n", r->fit.note.c_str());
    return 5;
  }
  return 0;
}

}  // namespace

void add_ghosts_commands(CLI::App& app, Action& action) {
  auto* g = app.add_subcommand(
      "ghosts", "Reflective ghosts: the centrosymmetric model g = c + k (c - s) fitted to a frame or a pair");
  g->require_subcommand(1);
  auto a = std::make_shared<GhostArgs>();
  auto* an = g->add_subcommand(
      "analyze",
      "Find the light sources and the ghost candidates (compact blobs not explained by the scene),\n"
      "fit the optical centre c (lenses are decentred by tens of px, so c is fitted, not assumed) and\n"
      "assign each ghost to a source with its ratio k and its distance from the source-centre line.\n"
      "The lens's ratios are shared: c and one set of ratios {k_i} are fitted jointly over every\n"
      "source (g_ij = c + k_i (c - s_j)), and a family counts when two or more sources share it.\n"
      "On a pair, candidates come from the flare layer (flare - GT); on a single frame, sharp-edged\n"
      "blobs (lit windows) are set aside as scene. The score: ghosts explained vs candidates left,\n"
      "the centre's 1-sigma; a weak fit is said (and is exit 5 with --strict). --pair / --capture\n"
      "store the result in the catalogue (per capture, replacing an earlier analysis).");
  an->add_option("IMAGE", a->image, "A frame (PNG/TIFF/JPEG, 8/16-bit, or camera RAW); not stored");
  an->add_option("--pair", a->pair, "A catalogued pair: analyse its flare layer, store on its flare capture")
      ->check(CLI::PositiveNumber);
  an->add_option("--capture", a->capture, "A catalogued capture: analyse the whole frame, store on it")
      ->check(CLI::PositiveNumber);
  an->add_option("--root", a->root, "Dataset root (with --pair / --capture)");
  an->add_flag("--json", a->json,
               "Print one JSON object (light_sources, centre, centre_sigma_px, centre_covariance_px2, families, score, "
               "ghosts with source/family/k, ...)");
  an->add_option("--overlay", a->overlay,
                 "Write a PNG: source-centre lines, ghosts with their k, unexplained candidates, the fitted centre");
  an->add_flag("--no-store", a->no_store, "With --pair / --capture: print only, leave the catalogue as it is");
  an->add_flag(
      "--strict", a->strict,
      "Exit 5 when the fit is weak: no centre, the centre only on a line (one source), its 1-sigma above 2 px,\n"
      "fewer than 4 ghosts, or under 30 % of the candidates' energy explained (the result is still printed and "
      "stored)");
  an->add_option("--line-tolerance", a->options.model.line_tolerance_px,
                 "A ghost is on its source-centre line within this, px")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 100.0));
  an->add_option("--max-decentre", a->options.model.max_decentre_fraction,
                 "Search the centre within this fraction of the diagonal of the frame centre")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  an->add_option("--min-snr", a->options.candidates.min_snr, "Blob detector response over its noise for a candidate")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1000.0));
  an->callback([&action, a] { action = [a] { return run_analyze(*a); }; });
}

}  // namespace flarerig::cli
