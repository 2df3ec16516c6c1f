// `flarerig reflect fuse`: ghost-free ground truth from a multi-view sequence of a static distant scene
// (issue #15 part 4) — every view registered to the reference, each view's ghosts predicted by the
// centrosymmetric model and masked, the rest fused per pixel by a median / trimmed mean. From view files
// (--views / --out), or from a catalogued sequence (--sequence / --root) into a catalogued reflective pair.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/commands.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/analysis/multiview_fusion.h"
#include "daemon/catalog/fused_ground_truth.h"
#include "daemon/catalog/reflective_pair_store.h"
#include "drivers/core/image_io.h"

namespace flarerig::cli {
namespace {

struct FuseArgs {
  std::vector<std::string> views;
  int reference = -1;
  std::int64_t sequence = 0;
  std::string out, support, estimator = "median", root, layers = "1";
  bool json = false, keep_reference = false;
  MultiviewFusionOptions options;
};

// `reference_line`: how the reference is named (its position in --views, or its view number in a sequence),
// `numbering`: after its file name, how that number counts.
void print_fusion(const MultiviewFusion& f, const FuseArgs& a, const std::string& reference_line,
                  const std::string& numbering = "") {
  std::printf("fused %zu views into %s (%s%s) with the %s, %.0f ms\n", f.views.size(), reference_line.c_str(),
              f.views[static_cast<size_t>(f.reference)].name.c_str(), numbering.c_str(), to_string(f.estimator),
              f.elapsed_ms);
  std::printf("lens model %s: centre (%.1f, %.1f) px, %zu ghost ratio(s)", f.lens_source.c_str(), f.lens.centre.x,
              f.lens.centre.y, f.lens.ratios.size());
  for (const auto& r : f.lens.ratios) std::printf(" k=%+.3f (r %.0f px)", r.k, r.radius_px);
  std::printf("\n");
  if (!f.note.empty()) std::printf("  note: %s\n", f.note.c_str());
  std::printf("  %-5s %-40s %9s %9s %8s %6s %7s %8s %6s\n", "view", "file", "shift x", "shift y", "inliers", "ecc",
              "ghosts", "masked", "layers");
  for (size_t i = 0; i < f.views.size(); ++i) {
    const auto& v = f.views[i];
    std::printf("  %-5zu %-40s %9.2f %9.2f %8d %6.3f %7zu %7.2f%% %6d%s\n", i, v.name.c_str(),
                v.registration.centre_shift.x, v.registration.centre_shift.y, v.registration.inliers,
                v.registration.ecc, v.ghosts.size(), 100 * v.masked_fraction, v.registration.layer_count(),
                static_cast<int>(i) == f.reference ? "  (reference)" : "");
    for (size_t j = 0; j < v.registration.layers.size(); ++j) {
      const auto& l = v.registration.layers[j];
      std::printf("        layer %zu%-32s %9.2f %9.2f %8d %6s %7s %7.2f%%  of the frame\n", j,
                  j == 0 ? " (dominant)" : "", l.centre_shift.x, l.centre_shift.y, l.inliers,
                  l.ecc_refined ? "ecc" : "-", "", 100 * l.frame_fraction);
    }
  }
  std::printf("support: mean %.2f views per pixel; %ld pixel(s) (%.3f%%) seen unmasked by no view (support 0) %s\n",
              f.mean_support, f.unsupported_pixels,
              100.0 * static_cast<double>(f.unsupported_pixels) / static_cast<double>(f.support.total()),
              a.options.unsupported_from_plain_stack ? "take the plain median of every view" : "keep the reference");
}

// A sequence's views are numbered from 1 wherever a person reads them — view-03-t1.png, "View 3 of 5" in
// the session's prompts — while the catalogue's view_idx (and the JSON) counts from 0.
void print_pair(const ReflectivePairRow& p) {
  std::printf("catalogued reflective pair %lld: sequence %lld, view %d (capture %lld, %s)\n",
              static_cast<long long>(p.id), static_cast<long long>(p.sequence_id), p.view_idx + 1,
              static_cast<long long>(p.reference_capture_id), p.reference_path.c_str());
  std::printf("  fused    %s  sha256 %s\n  support  %s  sha256 %s\n  report   %s  sha256 %s\n", p.fused_path.c_str(),
              p.fused_sha256.c_str(), p.support_path.c_str(), p.support_sha256.c_str(), p.report_path.c_str(),
              p.report_sha256.c_str());
  std::printf("  %d views, %s, mean support %.2f, %lld unsupported pixel(s), ", p.views_fused, p.estimator.c_str(),
              p.mean_support, static_cast<long long>(p.unsupported_pixels));
  if (p.centre)
    std::printf("optical centre (%.1f, %.1f) px\n", p.centre->x, p.centre->y);
  else
    std::printf("no lens model (no optical centre)\n");
}

int run_fuse_sequence(const FuseArgs& a) {
  const std::filesystem::path root(a.root);
  if (!std::filesystem::exists(root / Catalog::kFileName))
    return report_error({ErrorCode::NotFound, "no catalogue at " + (root / Catalog::kFileName).string(), false});
  if (a.reference == 0)
    return report_error(
        {ErrorCode::BadInput,
         "--reference with --sequence is a view number, from 1 as in the views' file names (view-01-t1.png)", false});
  auto catalog = open_catalog(rig_catalog_at(root));
  if (!catalog) return report_error(catalog.error());
  auto p = catalog_reflective_pair(*catalog, a.sequence,
                                   a.reference > 0 ? std::optional<int>(a.reference - 1) : std::nullopt, a.options);
  if (!p) return report_error(p.error());
  if (a.json) {
    nlohmann::json j = to_json(p->row);
    j["fusion"] = to_json(p->fusion);
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    print_fusion(p->fusion, a,
                 "view " + std::to_string(p->row.view_idx + 1) + " of sequence " + std::to_string(a.sequence));
    print_pair(p->row);
  }
  return 0;
}

int run_fuse(FuseArgs a) {
  if (a.estimator == "median")
    a.options.estimator = FusionEstimator::Median;
  else if (a.estimator == "trimmed-mean")
    a.options.estimator = FusionEstimator::TrimmedMean;
  else
    return report_error(
        {ErrorCode::BadInput, "--estimator is median or trimmed-mean, not '" + a.estimator + "'", false});
  a.options.fuse_everywhere = !a.keep_reference;
  if (a.layers == "auto")
    a.options.registration.max_layers = ViewRegistrationOptions::kAutoLayers;
  else if (a.layers == "1" || a.layers == "2" || a.layers == "3")
    a.options.registration.max_layers = a.layers[0] - '0';
  else
    return report_error({ErrorCode::BadInput, "--layers is auto, 1, 2 or 3, not '" + a.layers + "'", false});
  if (a.sequence > 0) return run_fuse_sequence(a);
  if (a.views.empty() || a.out.empty())
    return report_error({ErrorCode::BadInput,
                         "give the views and the output (--views A B C ... --out F) or a catalogued sequence "
                         "(--sequence ID --root R)",
                         false});
  if (a.views.size() < 3)
    return report_error({ErrorCode::BadInput,
                         "fusion needs at least 3 views (--views A B C ...), got " + std::to_string(a.views.size()),
                         false});
  const int reference = a.reference >= 0 ? a.reference : static_cast<int>(a.views.size()) / 2;
  if (reference >= static_cast<int>(a.views.size()))
    return report_error({ErrorCode::BadInput,
                         "--reference " + std::to_string(reference) + " is not one of the " +
                             std::to_string(a.views.size()) + " views (numbered from 0 in --views order)",
                         false});
  if (auto s = check_fused_image_path(a.out); !s) return report_error(s.error());
  if (!a.support.empty() && std::filesystem::path(a.support).extension() != ".png")
    return report_error({ErrorCode::BadInput, "--support is written as an 8-bit .png, not '" + a.support + "'", false});
  std::vector<std::filesystem::path> paths(a.views.begin(), a.views.end());
  auto f = fuse_view_files(paths, reference, a.options);
  if (!f) return report_error(f.error());
  if (auto s = write_fused_image(a.out, f->fused); !s) return report_error(s.error());
  if (!a.support.empty())
    if (auto s = write_support_image(a.support, f->support); !s) return report_error(s.error());
  if (a.json) {
    nlohmann::json j = to_json(*f);
    j["out"] = a.out;
    j["support_image"] = a.support.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.support);
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    print_fusion(*f, a, "the reference view " + std::to_string(reference), "; counted from 0 in --views order");
    std::printf("wrote %s%s%s\n", a.out.c_str(), a.support.empty() ? "" : " and ", a.support.c_str());
  }
  return 0;
}

struct ListArgs {
  std::string root;
  std::int64_t sequence = 0;
  bool json = false;
};

int run_list(const ListArgs& a) {
  auto catalog = open_catalog_read_only(rig_catalog_at(a.root));
  if (!catalog) return report_error(catalog.error());
  auto pairs = list_reflective_pairs(*catalog, a.sequence > 0 ? std::optional<RowId>(a.sequence) : std::nullopt);
  if (!pairs) return report_error(pairs.error());
  if (a.json) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& p : *pairs) j.push_back(to_json(p));
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%-5s %-8s %-5s %-44s %-40s %7s %8s %11s\n", "pair", "sequence", "view", "reference", "fused", "views",
              "support", "unsupported");
  for (const auto& p : *pairs)
    std::printf("%-5lld %-8lld %-5d %-44s %-40s %7d %8.2f %11lld\n", static_cast<long long>(p.id),
                static_cast<long long>(p.sequence_id), p.view_idx, p.reference_path.c_str(), p.fused_path.c_str(),
                p.views_fused, p.mean_support, static_cast<long long>(p.unsupported_pixels));
  std::printf("%zu reflective pair(s)\n", pairs->size());
  // What could be fused: every finished sequence with >= 3 accepted views, and how many of its views are fused.
  auto seqs = catalog->db().prepare(
      "SELECT s.id, s.views, (SELECT count(*) FROM view_capture v WHERE v.sequence_id = s.id AND v.accepted = 1), "
      "(SELECT count(*) FROM reflective_pair p WHERE p.sequence_id = s.id) FROM view_sequence s "
      "WHERE s.state = 'done' AND (?1 = 0 OR s.id = ?1) ORDER BY s.id");
  if (!seqs) return report_error(seqs.error());
  seqs->bind(1, a.sequence);
  bool header = false;
  for (;;) {
    auto row = seqs->step();
    if (!row) return report_error(row.error());
    if (!*row) break;
    const long long id = seqs->column_int(0);
    const long long accepted = seqs->column_int(2), fused = seqs->column_int(3);
    if (accepted < 3) continue;
    if (!header)
      std::printf("\nsequences that can be fused (flarerig reflect fuse --sequence ID --root %s [--reference VIEW]):\n",
                  a.root.c_str());
    header = true;
    std::printf("  sequence %lld: %lld of %lld views accepted, %lld fused\n", id, accepted,
                static_cast<long long>(seqs->column_int(1)), fused);
  }
  if (!header && pairs->empty())
    std::printf("no finished multi-view sequence to fuse (flarerig session start --kind multiview)\n");
  return 0;
}

}  // namespace

void add_reflect_commands(CLI::App& app, Action& action) {
  auto* r = app.add_subcommand("reflect",
                               "Reflective flare across views: ghost-free ground truth from a multi-view sequence");
  r->require_subcommand(1);
  auto a = std::make_shared<FuseArgs>();
  auto* fu = r->add_subcommand(
      "fuse",
      "Make the reference view's ghost-free ground truth from V >= 3 views of one static, distant night scene\n"
      "shot with the same exposure settings from camera positions a few tens of px apart (a slider).\n"
      "Ghosts lie on the line through their source and the lens's optical centre, g = c + k (c - s), so when\n"
      "the camera moves they move against the scene; what does not stay put across the views is flare.\n"
      "  1. every view is registered to the reference (ORB features + RANSAC homography, refined by ECC);\n"
      "  2. the lens's centre c and ghost ratios k are fitted on the reference's ghost layer (the reference\n"
      "     minus a plain median of the registered views), and every view's ghosts are predicted from its\n"
      "     own light sources and masked (a disc of the ghost's radius x 1.3 + --mask-margin);\n"
      "  3. each pixel is the median (or trimmed mean) of the registered views that are unmasked there.\n"
      "Pixels no view sees unmasked get support 0 (counted in the report) and the plain median of every\n"
      "view (--keep-unsupported: the reference's own pixel).\n"
      "Views farther apart than a ghost's diameter / (1 + k) give every ghost pixel support; nearer views\n"
      "leave holes. A near layer with parallax (facades a few metres away while the camera moves along a\n"
      "slider) is not registered by one homography: --layers auto gives each depth layer its own.\n"
      "With --sequence ID --root R (instead of --views / --out) the views are a finished multi-view sequence's\n"
      "accepted views; the fused view, its support and the fusion report are written under\n"
      "R/fused/sequence-NNNN/, hashed (SHA-256) and catalogued as a reflective pair: the reference view's\n"
      "capture with its ghost-free ground truth. A view is fused once; a second fusion of it is refused.\n"
      "Examples:\n"
      "  flarerig reflect fuse --views v0.tiff v1.tiff v2.tiff v3.tiff v4.tiff --reference 2 \\\n"
      "      --out fused.tiff --support support.png\n"
      "  flarerig reflect fuse --sequence 1 --root /data/ds --json      # the middle view of sequence 1\n"
      "  flarerig reflect list --root /data/ds");
  auto* views = fu->add_option("--views", a->views,
                               "The views, in slider order (PNG/TIFF/JPEG/RAW, any bit depth; linearised on load)")
                    ->expected(1, -1)
                    ->check(CLI::ExistingFile);
  fu->add_option("--reference", a->reference,
                 "The view to clean: its index from 0 in --views order, or with --sequence its view number\n"
                 "from 1, as in the views' file names (view-03-t1.png is view 3) (default: the middle one)")
      ->check(CLI::NonNegativeNumber);
  auto* out = fu->add_option("--out", a->out, "The fused view: .tif/.tiff = 32-bit float linear, .png = 16-bit linear");
  auto* support = fu->add_option(
      "--support", a->support, "Write the per-pixel support (number of views fused) as an 8-bit PNG, values = counts");
  auto* root = fu->add_option("--root", a->root, "Dataset root (with --sequence)");
  fu->add_option("--sequence", a->sequence,
                 "A multi-view sequence's id in the catalogue: fuse its views and catalogue the reflective pair")
      ->check(CLI::PositiveNumber)
      ->excludes(views)
      ->excludes(out)
      ->excludes(support)
      ->needs(root);
  fu->add_option("--estimator", a->estimator, "median | trimmed-mean")->capture_default_str();
  fu->add_option("--trim", a->options.trim_fraction, "trimmed-mean: fraction dropped at each end")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.49));
  fu->add_option("--mask-margin", a->options.mask_margin_px, "Margin added to every predicted ghost's disc, px")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 500.0));
  fu->add_option("--layers", a->layers,
                 "Homographies per view: 1 (a distant scene: everything moves alike) or auto (up to 3 depth layers:\n"
                 "near facades on a slider move by f t / Z px, more than the skyline). auto fits a homography on the\n"
                 "matches, another on those it leaves, and labels every pixel with the layer that fits it best;\n"
                 "where one homography explains the scene it registers exactly as 1. Use auto when part of the\n"
                 "frame moves against the rest by more than ~1 px between views: f t (1/Z_near - 1/Z_far), f in px\n"
                 "(a 6000 px wide frame at 35 mm: f = 5800 px; a 50 mm step moves a facade at 6 m by 48 px, the\n"
                 "skyline at 300 m by 1 px). Occlusion edges and a continuous depth range (a street receding)\n"
                 "are not modelled (docs/reflective.md)")
      ->capture_default_str();
  fu->add_flag("--keep-reference", a->keep_reference,
               "Keep the reference's own pixels outside its predicted ghosts (fuse only there)");
  fu->add_flag_callback(
      "--keep-unsupported", [a] { a->options.unsupported_from_plain_stack = false; },
      "Support-0 pixels keep the reference (default: the plain median of every registered view)");
  fu->add_flag("--json", a->json,
               "Print one JSON object (lens model, per-view registration and predicted ghosts, support)");
  fu->callback([&action, a] { action = [a] { return run_fuse(*a); }; });

  auto l = std::make_shared<ListArgs>();
  auto* li = r->add_subcommand(
      "list",
      "The catalogued reflective pairs: reference view, fused ground truth, hashes, support, optical centre\n"
      "Example:\n  flarerig reflect list --root /data/ds --json");
  li->add_option("--root", l->root, "Dataset root")->required();
  li->add_option("--sequence", l->sequence, "Only this multi-view sequence's pairs")->check(CLI::PositiveNumber);
  li->add_flag("--json", l->json, "Print one JSON array");
  li->callback([&action, l] { action = [l] { return run_list(*l); }; });
}

}  // namespace flarerig::cli
