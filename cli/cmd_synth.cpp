// `flarerig synth`: synthetic flare pairs the paper's way (variants base, r, rp, mr, mrp), and --preview.
#include <atomic>
#include <cstdio>
#include <memory>
#include <regex>

#include <signal.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "daemon/synth/synth_merge.h"
#include "daemon/synth/synth_run.h"

namespace flarerig::cli {
namespace {

struct SynthArgs {
  std::string backgrounds, scattering, reflective, variant = "base", light_source = "keep", shard, centre, out,
                                                   format = "png8", transfer = "gamma", root;
  int count = 0, size = 512, cache_mb = 512;
  std::uint64_t seed = 0;
  double share_radius = 0;
  std::int64_t calibration = 0;
  bool json = false, preview = false, quiet = false, isp = false, seed_given = false, allow_missing = false,
       keep_clipped = false, variant_given = false;
};

Result<synth::SynthOptions> to_options(const SynthArgs& a) {
  synth::SynthOptions o;
  auto v = synth::parse_variant(a.variant);
  if (!v) return std::unexpected(v.error());
  o.variant = *v;
  o.backgrounds = a.backgrounds;
  o.scattering = a.scattering;
  o.reflective = a.reflective;
  o.keep_light_source = a.light_source == "keep";
  o.count = a.preview ? 1 : a.count;
  o.size = a.size;
  o.seed = a.seed;
  o.out = a.out;
  o.png16 = a.format == "png16";
  o.srgb = a.transfer == "srgb";
  o.cache_bytes = static_cast<size_t>(a.cache_mb) << 20;
  o.progress = !a.quiet;
  o.isp = a.isp;
  if (a.share_radius > 0) o.share_radius_px = a.share_radius;
  if (a.calibration > 0) o.calibration = a.calibration;
  o.root = a.root;
  o.allow_missing = a.allow_missing;
  o.keep_clipped = a.keep_clipped;
  std::smatch m;
  if (!a.shard.empty()) {
    if (!std::regex_match(a.shard, m, std::regex(R"((\d+)/(\d+))")))
      return fail(ErrorCode::BadInput, "--shard takes i/N, e.g. 0/4");
    o.shard_index = std::stoi(m[1]);
    o.shard_count = std::stoi(m[2]);
  }
  if (!a.centre.empty()) {
    if (!std::regex_match(a.centre, m, std::regex(R"((-?[0-9.]+),(-?[0-9.]+))")))
      return fail(ErrorCode::BadInput, "--centre takes x,y in output pixels");
    o.centre = cv::Point2d(std::stod(m[1]), std::stod(m[2]));
  }
  return o;
}

std::atomic<bool> g_stop{false};

// Ctrl-C: the pair being made is finished (its meta, written last, marks it complete), then the run stops
// and says how far it got; a second Ctrl-C stops at once (SA_RESETHAND).
void on_interrupt(int) {
  g_stop.store(true);
  const char msg[] = "\nsynth: stopping after the pair being made (Ctrl-C again stops at once)\n";
  [[maybe_unused]] const auto n = ::write(STDERR_FILENO, msg, sizeof msg - 1);
}

int run_synth_command(const SynthArgs& a) {
  // Required unless a subcommand (merge) runs instead, so CLI11 cannot enforce them.
  std::vector<std::string> missing;
  if (a.backgrounds.empty()) missing.push_back("--backgrounds DIR|catalog:ROOT");
  if (a.scattering.empty()) missing.push_back("--scattering SRC");
  if (!a.seed_given) missing.push_back("--seed S");
  if (a.out.empty()) missing.push_back("--out DIR");
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    return report_error({ErrorCode::BadInput, "flarerig synth needs " + list + " (see flarerig synth --help)", false});
  }
  auto o = to_options(a);
  if (!o) return report_error(o.error());
  if (a.preview) {
    // The sheet is every variant side by side: a --variant would change nothing, and saying so beats two
    // byte-identical sheets without a word.
    if (a.variant_given)
      std::fprintf(
          stderr,
          "--preview: the sheet shows every variant (base r rp mr mrp) on one background whatever --variant says; "
          "--variant %s is not used (it is for --count N)\n",
          a.variant.c_str());
    if (auto s = synth::write_preview(*o, a.out); !s) return report_error(s.error());
    std::printf("preview written to %s (every variant: base r rp mr mrp, one background)\n", a.out.c_str());
    return 0;
  }
  if (a.count < 1) return report_error({ErrorCode::BadInput, "--count N is required (N >= 1)", false});
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  sa.sa_flags = SA_RESETHAND;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  o->stop = &g_stop;
  auto r = synth::run_synth(*o);
  if (!r) return report_error(r.error());
  if (r->interrupted) {
    std::fprintf(stderr,
                 "synth interrupted: %d of %d pair(s) complete in %s (%d written by this run). Run the same command "
                 "again to resume: "
                 "complete pairs are kept, the rest are made, then manifest.json is written.\n",
                 r->complete, r->total, a.out.c_str(), r->written);
    return 130;
  }
  const double floor_s = r->decode_seconds + r->encode_seconds;
  if (a.json) {
    nlohmann::json skipped = nlohmann::json::array();
    for (const auto& s : r->skipped) skipped.push_back({{"file", s.file}, {"reason", s.reason}});
    std::printf("%s\n", nlohmann::json{{"written", r->written},
                                       {"already_complete", r->already_complete},
                                       {"skipped", skipped},
                                       {"seconds", r->seconds},
                                       {"pairs_per_second", r->written > 0 ? r->written / r->seconds : 0.0},
                                       {"decode_seconds", r->decode_seconds},
                                       {"encode_seconds", r->encode_seconds},
                                       {"compose_seconds", r->compose_seconds},
                                       {"template_seconds", r->template_seconds},
                                       {"warnings", r->warnings},
                                       {"manifest", r->manifest.string()}}
                            .dump(2)
                            .c_str());
  } else {
    std::printf(
        "%d pair(s) written, %d already complete, %zu file(s) skipped; %.2f s (decode + encode %.2f s, compose %.2f "
        "s); manifest %s\n",
        r->written, r->already_complete, r->skipped.size(), r->seconds, floor_s, r->compose_seconds,
        r->manifest.c_str());
    for (const auto& s : r->skipped) std::printf("skipped %s: %s\n", s.file.c_str(), s.reason.c_str());
  }
  for (const auto& w : r->warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return 0;
}

}  // namespace

void add_synth_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<SynthArgs>();
  auto* s = app.add_subcommand("synth",
                               "Synthetic flare pairs the paper's way: backgrounds + scattering / reflective "
                               "templates, variants base|r|rp|mr|mrp");
  s->add_option("--backgrounds", a->backgrounds,
                "Folder of background images, or catalog:ROOT for the accepted pairs' GTs of a dataset root (linear, "
                "exposure-normalised); required");
  s->add_option("--scattering", a->scattering,
                "Scattering templates: a folder in Flare7K's layout, sim, or catalog:ROOT (real flare layers from "
                "ROOT's accepted pairs); required");
  s->add_option("--reflective", a->reflective,
                "Reflective templates: a folder in Flare7K's layout, sim, or catalog:ROOT (the ghosts of ROOT's "
                "accepted pairs' captures, from "
                "their stored `flarerig ghosts analyze --capture` results); needed by r, rp, mr, mrp");
  s->add_option_function<std::string>(
       "--variant",
       [a](const std::string& v) {
         a->variant = v;
         a->variant_given = true;
       },
       "base | r | rp | mr | mrp (docs/synthesis.md); not used by --preview, whose sheet shows every variant")
      ->check(CLI::IsMember({"base", "r", "rp", "mr", "mrp"}))
      ->default_str("base");
  s->add_option("--light-source", a->light_source, "keep the light source in the GT, or remove it (w/oL)")
      ->check(CLI::IsMember({"keep", "remove"}))
      ->capture_default_str();
  s->add_option("--count", a->count, "Number of pairs (items 0..N-1)");
  s->add_option("--size", a->size, "Output size (square crops of the backgrounds)")->capture_default_str();
  s->add_option_function<std::uint64_t>(
      "--seed",
      [a](std::uint64_t v) {
        a->seed = v;
        a->seed_given = true;
      },
      "Seed: item k depends only on (seed, k); required");
  s->add_option("--shard", a->shard, "i/N: write only the items k with k mod N == i");
  s->add_option("--centre", a->centre, "Optical centre x,y in output pixels (default: the image centre)");
  s->add_option("--out", a->out, "Output folder (with --preview: the sheet PNG); required");
  s->add_option("--format", a->format, "png8 (encoded with the pair's transfer curve) or png16 (linear)")
      ->check(CLI::IsMember({"png8", "png16"}))
      ->capture_default_str();
  s->add_option("--transfer", a->transfer, "gamma (Flare7K: random gamma in [1.8, 2.2]) or srgb")
      ->check(CLI::IsMember({"gamma", "srgb"}))
      ->capture_default_str();
  s->add_option("--cache-mb", a->cache_mb, "Memory budget for decoded templates")
      ->check(CLI::Range(16, 65536))
      ->capture_default_str();
  s->add_flag("--allow-missing", a->allow_missing,
              "A template folder's compound flares without a light source of the same name (and counts that differ, so "
              "Flare7K++'s "
              "by-index pairing does not apply): leave them out with a warning instead of refusing the folder");
  s->add_flag("--keep-clipped", a->keep_clipped,
              "--scattering catalog:ROOT: keep the templates whose flare frame is clipped over them (their brightest "
              "flare is cut "
              "flat; marked flare_clipped_px in the manifest) instead of skipping them");
  s->add_flag(
      "--isp", a->isp,
      "ISP-aware composition (Zhou et al. 2023): auto exposure and tone curve applied after the flare is added");
  s->add_option("--share-radius", a->share_radius,
                "mrp: sources share one scattering template only within PX (px at --size 512; default: no limit, the "
                "paper's MRP)")
      ->check(CLI::PositiveNumber);
  s->add_option("--calibration", a->calibration,
                "mrp: take the share radius from this calibration run's field similarity (in --root's catalogue)")
      ->check(CLI::PositiveNumber);
  s->add_option("--root", a->root,
                "Dataset root whose catalogue holds --calibration RUN (default: the catalog:ROOT of --scattering)");
  s->add_flag(
      "--preview", a->preview,
      "Write one sheet with every variant (base r rp mr mrp, whatever --variant says) on one background to --out");
  s->add_flag("--quiet", a->quiet, "No progress line on stderr");
  s->add_flag("--json", a->json, "Print a JSON summary");
  s->footer(
      "Examples:\n"
      "  flarerig synth --backgrounds bg/ --scattering Flare7K --reflective Flare7K --variant rp --count 1000 --seed 7 "
      "--out synth/\n"
      "  flarerig synth --backgrounds bg/ --scattering sim --reflective sim --variant mrp --count 100 --seed 7 --shard "
      "0/4 --out synth/\n"
      "  flarerig synth --backgrounds bg/ --scattering catalog:/data/rig --reflective sim --variant mrp --calibration "
      "3 --count 100 --seed 7 --out synth/\n"
      "  flarerig synth --backgrounds bg/ --scattering sim --reflective sim --variant rp --isp --count 100 --seed 7 "
      "--out synth/\n"
      "  flarerig synth --backgrounds catalog:/data/rig --scattering catalog:/data/rig --reflective sim --variant mrp "
      "--count 100 --seed 7 --out synth/\n"
      "  flarerig synth --backgrounds bg/ --scattering sim --reflective sim --seed 7 --preview --out sheet.png\n"
      "  flarerig synth merge synth/     # after every --shard i/4 has run into synth/\n"
      "Re-running skips items already complete (their meta/NAME.json exists). Each shard writes its own manifest;\n"
      "`flarerig synth merge OUT` checks the shards and joins them into the manifest.json an unsharded run writes.");
  auto m = std::make_shared<std::pair<std::string, bool>>();
  auto* merge = s->add_subcommand(
      "merge",
      "Check the shards of a sharded run in OUT (all present, same options, complete) and join their manifests "
      "into OUT/manifest.json, as one unsharded run writes it");
  merge->add_option("OUT", m->first, "The --out folder every shard wrote into")->required();
  merge->add_flag("--json", m->second, "Print a JSON summary");
  merge->callback([&action, m] {
    action = [m] {
      auto r = synth::merge_shards(m->first);
      if (!r) return report_error(r.error());
      if (m->second)
        std::printf(
            "%s\n",
            nlohmann::json{
                {"shards", r->shards}, {"items", r->items}, {"skipped", r->skipped}, {"manifest", r->manifest.string()}}
                .dump(2)
                .c_str());
      else
        std::printf("%d shard(s), %d item(s), %d skipped file(s): %s\n", r->shards, r->items, r->skipped,
                    r->manifest.c_str());
      return 0;
    };
  });
  s->callback([&action, a, s] {
    if (s->got_subcommand("merge")) return;
    action = [a] { return run_synth_command(*a); };
  });
}

}  // namespace flarerig::cli
