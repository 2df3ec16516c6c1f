// `flarerig catalog stats`: what a dataset root holds.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "daemon/catalog/catalog.h"

namespace flarerig::cli {
namespace {

struct StatsArgs {
  std::string root;
  bool json = false;
};

int run_stats(const StatsArgs& a) {
  auto cat = Catalog::open_read_only(a.root);
  if (!cat) return report_error(cat.error());
  auto s = cat->stats();
  if (!s) return report_error(s.error());
  if (a.json) {
    nlohmann::json j = {{"sessions", s->sessions}, {"scenes", s->scenes}, {"degradations", s->degradations},
                        {"captures", s->captures_by_kind},
                        {"pairs", {{"accepted", s->pairs_accepted}, {"rejected", s->pairs_rejected}}},
                        {"pairs_by_degradation", s->pairs_by_degradation}, {"bytes", s->bytes}};
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("sessions %lld  scenes %lld  degradations %lld\n", static_cast<long long>(s->sessions),
              static_cast<long long>(s->scenes), static_cast<long long>(s->degradations));
  std::printf("captures:");
  for (const auto& [k, v] : s->captures_by_kind) std::printf("  %s %lld", k.c_str(), static_cast<long long>(v));
  std::printf("\npairs: accepted %lld  rejected %lld\n", static_cast<long long>(s->pairs_accepted), static_cast<long long>(s->pairs_rejected));
  std::printf("on disk: %.1f MB\n", static_cast<double>(s->bytes) / 1e6);
  return 0;
}

}  // namespace

void add_catalog_commands(CLI::App& app, Action& action) {
  auto* cat = app.add_subcommand("catalog", "Query and verify a dataset catalogue (read-only; `migrate` upgrades an old one)");
  cat->require_subcommand(1);
  auto a = std::make_shared<StatsArgs>();
  auto* st = cat->add_subcommand("stats", "Counts: sessions, scenes, captures by kind, pairs accepted and rejected, bytes");
  st->add_option("--root", a->root, "Dataset root (holds catalog.sqlite)")->required();
  st->add_flag("--json", a->json, "JSON output");
  st->callback([&action, a] { action = [a] { return run_stats(*a); }; });
  add_catalog_query_commands(cat, action);
  add_catalog_sync_command(cat, action);
  add_calibration_queries(cat, action);
  auto mroot = std::make_shared<std::string>();
  auto* mig = cat->add_subcommand("migrate", "Upgrade a catalogue written by an older flarerig to this schema version (append-only migrations)");
  mig->add_option("--root", *mroot, "Dataset root")->required();
  mig->callback([&action, mroot] {
    action = [mroot] {
      if (!std::filesystem::exists(std::filesystem::path(*mroot) / Catalog::kFileName))
        return report_error({ErrorCode::NotFound, "no catalogue at " + (std::filesystem::path(*mroot) / Catalog::kFileName).string(), false});
      auto c = Catalog::open(*mroot);
      if (!c) return report_error(c.error());
      std::printf("%s is at schema version %lld\n", (std::filesystem::path(*mroot) / Catalog::kFileName).c_str(),
                  static_cast<long long>(*c->db().query_int("PRAGMA user_version")));
      return 0;
    };
  });
}

}  // namespace flarerig::cli
