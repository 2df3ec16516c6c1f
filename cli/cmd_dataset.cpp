// `flarerig export` (pairs for training) and `flarerig eval` (score a flare-removal model on real pairs).
#include <cstdio>
#include <memory>

#include <fmt/format.h>

#include "cli/catalog_args.h"
#include "daemon/catalog/catalog_location.h"
#include "cli/commands.h"
#include "daemon/dataset/export.h"
#include "daemon/dataset/export_shared.h"
#include "daemon/dataset/export_tiles.h"
#include "daemon/dataset/eval_flare7k.h"
#include "daemon/dataset/export_views.h"
#include "daemon/dataset/pair_metrics.h"

namespace flarerig::cli {
namespace {

struct ExportArgs {
  std::string root, out, layout = "flare7k", format = "png8", crop_policy = "cover", catalog, rig, files;
  bool copy = false, link = false, json = false, force = false;
  int crop = 0, stride = 0;
  PairFilterArgs filter;
  std::int64_t sequence = 0;
  double sensor_width_mm = 0;
};

// --layout colmap | nerfstudio: a multi-view sequence for reconstruction (export_views.h).
int run_view_export(Catalog& cat, const ExportArgs& a) {
  auto r = export_view_sequence(cat, {a.layout, a.out, a.sequence, a.sensor_width_mm, a.force});
  if (!r) return report_error(r.error());
  if (a.json) {
    std::printf(
        "%s\n",
        nlohmann::json{{"sequence", r->sequence_id},
                       {"views", r->views},
                       {"focal_px", r->focal_px ? nlohmann::json(*r->focal_px) : nlohmann::json(nullptr)},
                       {"note", r->note},
                       {"script", r->script.empty() ? nlohmann::json(nullptr) : nlohmann::json(r->script.string())}}
            .dump(2)
            .c_str());
  } else {
    std::printf("exported view sequence %lld: %d view(s) to %s/images", static_cast<long long>(r->sequence_id),
                r->views, a.out.c_str());
    if (r->focal_px)
      std::printf(", %s with f = %.2f px", a.layout == "colmap" ? "cameras.txt" : "transforms.json", *r->focal_px);
    std::printf("\n");
    if (!r->note.empty()) std::printf("note: %s\n", r->note.c_str());
    if (!r->script.empty())
      std::printf(
          "reconstruct: sh %s   (COLMAP on the CPU with the flags a slider sequence needs; docs/reflective.md)\n",
          r->script.c_str());
  }
  return 0;
}

Result<ExportReport> export_from_shared(const ExportArgs& a, const ExportOptions& o) {
  if (root_conflicts_with_catalog(a.root)) return fail(ErrorCode::BadInput, "--root and --catalog: pick one catalogue");
  if (a.layout == "colmap" || a.layout == "nerfstudio")
    return fail(ErrorCode::BadInput,
                "--layout " + a.layout +
                    " exports one rig's view sequence: use --root (the shared catalogue holds pairs across rigs)");
  auto shared = shared::SharedCatalog::open(a.catalog);
  if (!shared) return std::unexpected(shared.error());
  return shared::export_shared_pairs(*shared,
                                     {o, a.rig.empty() ? std::nullopt : std::optional<std::string>(a.rig), a.files});
}

int run_export(const ExportArgs& a) {
  auto f = a.filter.to_filter();
  if (!f) return report_error(f.error());
  ExportOptions o{a.layout, a.out, *f, a.copy, a.format, a.crop, a.stride, a.crop_policy, a.force};
  Result<ExportReport> r;
  if (!a.catalog.empty()) {
    r = export_from_shared(a, o);
  } else {
    if (!a.rig.empty() || !a.files.empty())
      return report_error(
          {ErrorCode::BadInput,
           "--rig and --files choose among a shared catalogue's rigs and files: use them with --catalog", false});
    if (a.root.empty())
      return report_error(
          {ErrorCode::BadInput, "which catalogue? --root DATASET or --catalog postgresql://...", false});
    auto cat = open_catalog_read_only(rig_catalog_at(a.root));
    if (!cat) return report_error(cat.error());
    if (a.layout == "colmap" || a.layout == "nerfstudio") return run_view_export(*cat, a);
    r = export_pairs(*cat, o);
  }
  if (!r) return report_error(r.error());
  if (a.json) {
    std::printf("%s\n", nlohmann::json{{"pairs", r->pairs},
                                       {"linked", r->files_linked},
                                       {"written", r->files_written},
                                       {"unchanged", r->files_unchanged},
                                       {"removed", r->files_removed},
                                       {"crop_tiles", r->crop_notes},
                                       {"manifest", r->manifest.string()}}
                            .dump(2)
                            .c_str());
  } else {
    std::printf(
        "exported %d pair(s) to %s: %d linked, %d written, %d unchanged, %d removed (of the previous export); manifest "
        "%s\n",
        r->pairs, a.out.c_str(), r->files_linked, r->files_written, r->files_unchanged, r->files_removed,
        r->manifest.c_str());
    for (const auto& note : r->crop_notes)
      std::printf("crop %d (%s): %s\n", a.crop, a.crop_policy.c_str(), note.c_str());
  }
  for (const auto& w : r->warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return 0;
}

struct EvalArgs {
  std::string root, pred, metrics = "linear";
  bool baseline = false, json = false;
  PairFilterArgs filter;
};

std::string number(const nlohmann::json& v, const char* fmt) {
  char b[32];
  if (v.is_null()) return "-";
  std::snprintf(b, sizeof b, fmt, v.get<double>());
  return b;
}

// --metrics flare7k: evaluate.py's numbers (eval_flare7k.h).
int print_flare7k(Catalog& cat, const EvalArgs& a, const PairFilter& f) {
  auto r = evaluate_pairs_flare7k(cat, {a.pred, f, a.baseline});
  if (!r) return report_error(r.error());
  if (a.json) {
    std::printf(
        "%s\n",
        nlohmann::json{{"metrics", "flare7k"}, {"mean", r->mean}, {"images", r->per_pair}, {"missing", r->missing}}
            .dump(2)
            .c_str());
    return r->missing.empty() ? 0 : 5;
  }
  std::printf("%-46s %8s %7s %8s %8s %11s\n", "image", "PSNR", "SSIM", "G-PSNR", "S-PSNR", "Global-PSNR");
  for (const auto& p : r->per_pair)
    std::printf("%-46s %8s %7s %8s %8s %11s\n", p["name"].get<std::string>().c_str(), number(p["psnr"], "%.2f").c_str(),
                number(p["ssim"], "%.4f").c_str(), number(p["g_psnr"], "%.2f").c_str(),
                number(p["s_psnr"], "%.2f").c_str(), number(p["global_psnr"], "%.2f").c_str());
  const auto& m = r->mean;
  std::printf("%-46s %8s %7s %8s %8s %11s\n", a.baseline ? "mean (baseline: no removal)" : "mean",
              number(m["psnr"], "%.2f").c_str(), number(m["ssim"], "%.4f").c_str(), number(m["g_psnr"], "%.2f").c_str(),
              number(m["s_psnr"], "%.2f").c_str(), number(m["global_psnr"], "%.2f").c_str());
  std::printf("score (G-PSNR + S-PSNR + Global-PSNR) / 3: %s\n", number(m["score"], "%.2f").c_str());
  const auto& py = m["evaluate_py"];
  std::printf("evaluate.py on the same files (mask areas / 512^2): Score %s, G-PSNR %s, S-PSNR %s, Global-PSNR %s\n",
              number(py["score"], "%.2f").c_str(), number(py["g_psnr"], "%.2f").c_str(),
              number(py["s_psnr"], "%.2f").c_str(), number(py["global_psnr"], "%.2f").c_str());
  for (const auto& n : r->missing) std::printf("no prediction for %s\n", n.c_str());
  return r->missing.empty() ? 0 : 5;
}

int run_eval(const EvalArgs& a) {
  if (a.pred.empty() && !a.baseline)
    return report_error({ErrorCode::BadInput, "give --pred DIR (the model's outputs) or --baseline", false});
  auto cat = open_catalog_read_only(rig_catalog_at(a.root));
  if (!cat) return report_error(cat.error());
  auto f = a.filter.to_filter();
  if (!f) return report_error(f.error());
  if (a.metrics == "flare7k") return print_flare7k(*cat, a, *f);
  auto r = evaluate_pairs(*cat, {a.pred, *f, a.baseline});
  if (!r) return report_error(r.error());
  if (a.json) {
    std::printf("%s\n",
                nlohmann::json{{"mean", r->mean}, {"pairs", r->per_pair}, {"missing", r->missing}}.dump(2).c_str());
  } else {
    auto num = [](const nlohmann::json& v, const char* fmt) {
      char b[32];
      if (v.is_null()) return std::string("-");
      std::snprintf(b, sizeof b, fmt, v.get<double>());
      return std::string(b);
    };
    std::printf("%-40s %8s %7s %12s %12s %10s %10s\n", "pair", "PSNR", "SSIM", "PSNR source", "SSIM source",
                "PSNR glare", "SSIM glare");
    for (const auto& p : r->per_pair)
      std::printf("%-40s %8s %7s %12s %12s %10s %10s\n", p["name"].get<std::string>().c_str(),
                  num(p["psnr"], "%.2f").c_str(), num(p["ssim"], "%.4f").c_str(),
                  num(p["psnr_sources"], "%.2f").c_str(), num(p["ssim_sources"], "%.4f").c_str(),
                  num(p["psnr_glare"], "%.2f").c_str(), num(p["ssim_glare"], "%.4f").c_str());
    const auto& m = r->mean;
    // The mean says what it is over: with predictions missing it is not the dataset's.
    const std::string mean_label =
        fmt::format("mean of {} pair(s){}", r->per_pair.size(), a.baseline ? " (baseline: no removal)" : "");
    std::printf("%-40s %8s %7s %12s %12s %10s %10s\n", mean_label.c_str(), num(m["psnr"], "%.2f").c_str(),
                num(m["ssim"], "%.4f").c_str(), num(m["psnr_sources"], "%.2f").c_str(),
                num(m["ssim_sources"], "%.4f").c_str(), num(m["psnr_glare"], "%.2f").c_str(),
                num(m["ssim_glare"], "%.4f").c_str());
    for (const auto& n : r->missing) std::printf("no prediction for %s\n", n.c_str());
    if (!r->missing.empty())
      std::fprintf(stderr,
                   "flarerig eval: %zu of %zu pair(s) have no prediction in %s: the mean covers only the %zu with one "
                   "(exit 5: incomplete)\n",
                   r->missing.size(), r->missing.size() + r->per_pair.size(), a.pred.c_str(), r->per_pair.size());
  }
  return r->missing.empty() ? 0 : 5;
}

}  // namespace

void add_dataset_commands(CLI::App& app, Action& action) {
  auto e = std::make_shared<ExportArgs>();
  auto* ex = app.add_subcommand(
      "export", "Export pairs for training: input/ + gt/ (Flare7K/BasicSR style) or pairs.csv, with manifest.json");
  ex->add_option("--root", e->root, "Dataset root");
  ex->add_option("--catalog", e->catalog,
                 "Export from the lab's shared catalogue instead (postgresql://..., filled by `catalog sync`): "
                 "every rig's pairs that match the filters, names prefixed by the rig (r<uid>_...)");
  ex->add_option("--rig", e->rig, "With --catalog: only this rig (its uid, host name or dataset root)");
  ex->add_option(
      "--files", e->files,
      "With --catalog: take the files from the store `catalog sync --files DEST` filled (DEST/<rig uid>/<path>) "
      "instead of each rig's recorded root; either way every file's SHA-256 is checked first");
  ex->add_option("--out", e->out, "Export directory (outside the dataset root)")->required();
  ex->add_option("--layout", e->layout,
                 "flare7k (input/, gt/ and mask/, matching names: what Flare7K's evaluate.py and ImageMask_Pair_Loader "
                 "read), pairs-csv, "
                 "or for a multi-view sequence colmap (images/ + cameras.txt) / "
                 "nerfstudio (images/ + transforms.json)")
      ->check(CLI::IsMember({"flare7k", "pairs-csv", "colmap", "nerfstudio"}));
  ex->add_option("--sequence", e->sequence, "colmap / nerfstudio: the view sequence id (default: the newest)");
  ex->add_option("--sensor-width-mm", e->sensor_width_mm,
                 "colmap / nerfstudio: the sensor width, for the focal length in px (the sim camera's is known; a real "
                 "body's is not in its metadata)");
  ex->add_option("--format", e->format, kExportFormats)
      ->check(CLI::IsMember({"png8", "png16-srgb", "png16", "tiff"}))
      ->capture_default_str();
  auto* copy = ex->add_flag("--copy", e->copy, "Copy files (default: hard links when on the same filesystem)");
  auto* link = ex->add_flag("--link", e->link, "Hard links where possible (the default)");
  copy->excludes(link);
  ex->add_option("--crop", e->crop, "Cut pairs into CROP x CROP tiles (see --crop-policy for the remainder)");
  ex->add_option("--crop-policy", e->crop_policy, std::string("When CROP does not divide the frame: ") + kCropPolicies)
      ->check(CLI::IsMember({"cover", "drop"}))
      ->capture_default_str();
  ex->add_option("--stride", e->stride, "Tile step (default: CROP)");
  ex->add_flag("--force", e->force,
               "Export into a folder that holds other files than a previous flarerig export (they are left alone), "
               "or re-encode a previous export made with another --format / --layout / --crop");
  ex->add_flag("--json", e->json, "Print a JSON summary");
  add_pair_filter_options(ex, e->filter);
  ex->footer(
      "For Flare7K's own code (the default --layout flare7k --format png8):\n"
      "  flarerig export --root R --out F7K            # F7K/input, F7K/gt: 8-bit sRGB; F7K/mask: light source "
      "[0,0,255],\n"
      "                                                # glare [255,255,0], streak [255,0,0] (docs/dataset.md)\n"
      "  python evaluate.py --input OUT --gt F7K/gt --mask F7K/mask   # the numbers of: flarerig eval --metrics "
      "flare7k --pred OUT\n"
      "  flarerig export --root R --out T --crop 512   # 512x512 tiles <name>_y<Y>_x<X>.png; eval finds predictions by "
      "these names\n\n"
      "--out must be empty, new, or a previous flarerig export (it has manifest.json). "
      "Re-running with the same options changes nothing; other options need --force and re-encode every file "
      "(a new file renamed over the old one, never written through a hard link into the dataset). Hard-linked files "
      "share bytes with the dataset: "
      "use --copy if training code might write into the export.\n\n"
      "From the lab's shared catalogue (every rig; files from the sync's --files store, hashes checked):\n"
      "  flarerig export --catalog postgresql://flarerig@labdb/flarerig --files /shared/flarerig-files \\\n"
      "      --degradation oil --min-sources 6 --since 2026-12-01 --out oil-december/\n\n"
      "A multi-view sequence for reconstruction (the accepted views, 8-bit sRGB, in view order):\n"
      "  flarerig export --root R --out O --layout colmap      # images/, cameras.txt and run_colmap.sh; then:\n"
      "  sh O/run_colmap.sh                                    # COLMAP (CPU) with the exported intrinsics kept fixed "
      "and the\n"
      "      initial-pair angle a slider's short baseline needs (2 deg; COLMAP's default 16 finds no initial pair)\n"
      "  flarerig export --root R --out O --layout nerfstudio  # transforms.json: intrinsics + the slider's nominal "
      "poses;\n"
      "      or ns-process-data images --data O/images to let COLMAP find the poses");
  ex->callback([&action, e] { action = [e] { return run_export(*e); }; });

  auto v = std::make_shared<EvalArgs>();
  auto* ev = app.add_subcommand(
      "eval", "PSNR / SSIM of a flare-removal model's outputs against the GT, whole frame and masked");
  ev->add_option("--root", v->root, "Dataset root")->required();
  ev->add_option("--pred", v->pred,
                 "Directory of predictions named like the export: <name>.png (or .tif .tiff .jpg .jpeg .bmp), or the "
                 "tiles of `export --crop` (<name>_y<Y>_x<X>.png, each scored against its crop of the pair)");
  ev->add_option("--metrics", v->metrics,
                 "linear (default: flarerig's own, on linear luminance, data range 1: PSNR, SSIM with an 11x11 "
                 "Gaussian, inside the light "
                 "sources and the glare) or flare7k (Flare7K's evaluate.py: PSNR, SSIM (skimage, 7x7 window, per RGB "
                 "channel), G-PSNR, "
                 "S-PSNR, Global-PSNR and their mean score, on the 8-bit sRGB files and the mask `export --layout "
                 "flare7k` writes)")
      ->check(CLI::IsMember({"linear", "flare7k"}))
      ->capture_default_str();
  ev->add_flag("--baseline", v->baseline, "Score the flare inputs themselves (no removal)");
  ev->add_flag("--json", v->json, "Per pair and mean, as JSON");
  ev->footer(
      "--metrics flare7k divides each masked PSNR's squared error by the region's own area. Flare7K's evaluate.py "
      "divides by\n"
      "sum(mask)/(512*512), which is right on its 512x512 test images only: on W x H frames its G-PSNR, S-PSNR and "
      "Global-PSNR\n"
      "read 10*log10(W*H/512^2) dB higher (+4.26 dB on 1024x683, 0 on 512x512 tiles). Both are printed; --json has\n"
      "evaluate_py {g_psnr, s_psnr, global_psnr, score}. PSNR and SSIM need no such correction.\n\n"
      "  flarerig eval --root R --baseline --metrics flare7k       # the do-nothing model\n"
      "  flarerig eval --root R --pred OUT --metrics flare7k --json\n"
      "  flarerig export --root R --out T --crop 512 && flarerig eval --root R --pred T/input --metrics flare7k   # "
      "tiles, by their names\n"
      "  python evaluate.py --input OUT --gt F7K/gt --mask F7K/mask   # Flare7K's own, on `export --out F7K`: the same "
      "PSNR, SSIM and\n"
      "                                                               # the evaluate.py line's G-/S-/Global-PSNR "
      "(docs/dataset.md)");
  add_pair_filter_options(ev, v->filter);
  ev->callback([&action, v] { action = [v] { return run_eval(*v); }; });
}

}  // namespace flarerig::cli
