// `flarerig catalog stats`: what a dataset root holds.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/catalog/catalog.h"
#include "daemon/catalog/pg/rig_reader.h"
#include "daemon/catalog/pg/shared_stats.h"

namespace flarerig::cli {
namespace {

struct StatsArgs {
  std::string root, catalog, rig;
  bool json = false;
};

nlohmann::json stats_json(const CatalogStats& s) {
  return {{"sessions", s.sessions},
          {"scenes", s.scenes},
          {"degradations", s.degradations},
          {"captures", s.captures_by_kind},
          {"pairs", {{"accepted", s.pairs_accepted}, {"rejected", s.pairs_rejected}}},
          {"pairs_by_degradation", s.pairs_by_degradation},
          {"bytes", s.bytes}};
}

void print_stats(const CatalogStats& s, const char* indent) {
  std::printf("%ssessions %lld  scenes %lld  degradations %lld\n", indent, static_cast<long long>(s.sessions),
              static_cast<long long>(s.scenes), static_cast<long long>(s.degradations));
  std::printf("%scaptures:", indent);
  for (const auto& [k, v] : s.captures_by_kind) std::printf("  %s %lld", k.c_str(), static_cast<long long>(v));
  std::printf("\n%spairs: accepted %lld  rejected %lld\n", indent, static_cast<long long>(s.pairs_accepted),
              static_cast<long long>(s.pairs_rejected));
  std::printf("%son disk: %.1f MB\n", indent, static_cast<double>(s.bytes) / 1e6);
}

// Every rig of the shared catalogue (or --rig's), then the lab's total.
int run_shared_stats(const StatsArgs& a) {
  auto shared = shared::SharedCatalog::open(a.catalog);
  if (!shared) return report_error(shared.error());
  auto s = shared::shared_stats(*shared, a.rig.empty() ? std::nullopt : std::optional<std::string>(a.rig));
  if (!s) return report_error(s.error());
  if (a.json) {
    nlohmann::json rigs = nlohmann::json::array();
    for (const auto& r : s->rigs) {
      nlohmann::json j = stats_json(r.stats);
      j["rig_uid"] = r.rig_uid;
      j["host"] = r.host;
      j["root"] = r.root;
      j["last_synced_at"] = r.last_synced_at;
      rigs.push_back(std::move(j));
    }
    std::printf("%s\n", nlohmann::json{{"rigs", rigs}, {"total", stats_json(s->total)}}.dump(2).c_str());
    return 0;
  }
  for (const auto& r : s->rigs) {
    std::printf("rig %s  %s:%s  (last sync %s)\n", r.rig_uid.c_str(), r.host.c_str(), r.root.c_str(),
                r.last_synced_at.c_str());
    print_stats(r.stats, "  ");
  }
  if (s->rigs.empty()) {
    std::printf("no rig has synced into this catalogue yet (flarerig catalog sync --root R --to URL)\n");
    return 0;
  }
  std::printf("total over %zu rig(s)\n", s->rigs.size());
  print_stats(s->total, "  ");
  return 0;
}

int run_stats(const StatsArgs& a) {
  if (!a.catalog.empty()) {
    if (root_conflicts_with_catalog(a.root))
      return report_error({ErrorCode::BadInput, "--root and --catalog: pick one catalogue", false});
    return run_shared_stats(a);
  }
  if (!a.rig.empty())
    return report_error(
        {ErrorCode::BadInput, "--rig selects among the rigs of a shared catalogue: use it with --catalog", false});
  if (a.root.empty())
    return report_error({ErrorCode::BadInput, "which catalogue? --root DATASET or --catalog postgresql://...", false});
  auto cat = open_catalog_read_only(rig_catalog_at(a.root));
  if (!cat) return report_error(cat.error());
  auto s = cat->stats();
  if (!s) return report_error(s.error());
  auto runs = cat->db().query_int("SELECT count(*) FROM calibration_run");
  if (!runs) return report_error(runs.error());
  if (a.json) {
    nlohmann::json j = stats_json(*s);
    j["calibration_runs"] = *runs;
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  print_stats(*s, "");
  if (*runs > 0)
    std::printf("calibration runs %lld (flarerig catalog calibrations; not counted as sessions)\n",
                static_cast<long long>(*runs));
  return 0;
}

}  // namespace

void add_catalog_commands(CLI::App& app, Action& action) {
  auto* cat =
      app.add_subcommand("catalog", "Query and verify a dataset catalogue (read-only; `migrate` upgrades an old one)");
  cat->require_subcommand(1);
  auto a = std::make_shared<StatsArgs>();
  auto* st =
      cat->add_subcommand("stats", "Counts: sessions, scenes, captures by kind, pairs accepted and rejected, bytes");
  st->add_option("--root", a->root, "Dataset root (holds catalog.sqlite)");
  st->add_option("--catalog", a->catalog,
                 "The lab's shared catalogue instead (postgresql://..., filled by `catalog sync`): each rig's counts, "
                 "then the total");
  st->add_option("--rig", a->rig, "With --catalog: only this rig (its uid, host name or dataset root)");
  st->add_flag("--json", a->json, "JSON output ({\"rigs\": [...], \"total\": {...}} with --catalog)");
  st->footer(
      "Examples:\n  flarerig catalog stats --root /data/rig-dslr\n  flarerig catalog stats --catalog "
      "postgresql://flarerig@labdb/flarerig --json");
  st->callback([&action, a] { action = [a] { return run_stats(*a); }; });
  add_catalog_query_commands(cat, action);
  add_catalog_sync_command(cat, action);
  add_calibration_queries(cat, action);
  // `catalog server init`: the lab admin, once per rig: the rig's read-only role for `catalog sql`.
  auto* server =
      cat->add_subcommand("server", "The lab's PostgreSQL server: what its admin sets up (docs/lab.md, \"Roles\")");
  server->require_subcommand(1);
  auto iroot = std::make_shared<std::string>();
  auto* init = server->add_subcommand(
      "init",
      "Make (or renew) the rig's read-only role that `catalog sql` connects as, and write its URL to "
      "ROOT/.flarerig-sql.url (0600). Run once per rig, with FLARERIG_CATALOG naming a superuser");
  init->add_option("--root", *iroot, "Dataset root of the rig")->required();
  init->callback([&action, iroot] {
    action = [iroot] {
      const CatalogLocation where = rig_catalog_at(*iroot);
      if (!where.on_postgres())
        return report_error(
            {ErrorCode::BadInput,
             "catalog server init sets up a rig on PostgreSQL: set FLARERIG_CATALOG to the server's URL", false});
      auto r = init_rig_reader(where);
      if (!r) return report_error(r.error());
      std::printf(
          "role %s: reads this rig's catalogue only (read-only transactions, 5 s statements); its URL is in %s\n",
          r->role.c_str(), r->url_file.string().c_str());
      return 0;
    };
  });
  auto mroot = std::make_shared<std::string>();
  auto* mig = cat->add_subcommand(
      "migrate", "Upgrade a catalogue written by an older flarerig to this schema version (append-only migrations)");
  mig->add_option("--root", *mroot, "Dataset root")->required();
  mig->callback([&action, mroot] {
    action = [mroot] {
      const CatalogLocation where = rig_catalog_at(*mroot);
      if (!where.on_postgres() && !std::filesystem::exists(std::filesystem::path(*mroot) / Catalog::kFileName))
        return report_error({ErrorCode::NotFound,
                             "no catalogue at " + (std::filesystem::path(*mroot) / Catalog::kFileName).string(),
                             false});
      auto c = open_catalog(where);
      if (!c) return report_error(c.error());
      auto version = c->db().schema_version();
      if (!version) return report_error(version.error());
      std::printf("%s is at schema version %lld%s\n", where.describe().c_str(), static_cast<long long>(*version),
                  where.on_postgres() ? " (the shared schema; the rig's views made for it)" : "");
      return 0;
    };
  });
}

}  // namespace flarerig::cli
