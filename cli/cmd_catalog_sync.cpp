// `flarerig catalog sync --root R --to postgresql://...`: pushes a rig's catalogue into the lab's shared
// one (docs/lab.md); `--files DEST` also copies the files to shared storage, verifying each copy's hash.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "cli/commands.h"
#include "daemon/catalog/pg/file_copy.h"
#include "daemon/catalog/pg/rig_identity.h"
#include "daemon/catalog/pg/shared_sync.h"

namespace flarerig::cli {
namespace {

struct SyncArgs {
  std::string root, to, files;
  int batch = 2000;
  bool moved = false, json = false;
};

int run_sync(const SyncArgs& a) {
  if (!shared::is_postgres_url(a.to))
    return report_error(
        {ErrorCode::BadInput, "--to is the shared catalogue's postgresql:// URL, not '" + a.to + "'", false});
  auto local = Catalog::open_read_only(a.root);
  if (!local) return report_error(local.error());
  auto remote = shared::SharedCatalog::open(a.to);
  if (!remote) return report_error(remote.error());
  const bool tty = isatty(fileno(stderr));
  // One line per table (rewritten in place on a terminal) on stderr; stdout carries the result.
  std::string current;
  auto progress = [&](const std::string& table, std::int64_t done, std::int64_t total) {
    if (tty)
      std::fprintf(stderr, "\rsync: %-18s %lld/%lld rows", table.c_str(), static_cast<long long>(done),
                   static_cast<long long>(total));
    else if (done == total)
      std::fprintf(stderr, "sync: %s %lld/%lld rows\n", table.c_str(), static_cast<long long>(done),
                   static_cast<long long>(total));
    if (tty && done == total) std::fprintf(stderr, "\n");
  };
  shared::SyncOptions o;
  o.batch_keys = a.batch;
  o.moved = a.moved;
  auto r = shared::sync_catalog(*local, *remote, o, progress);
  if (!r) {
    if (r.error().code == ErrorCode::Disconnected)
      std::fprintf(stderr,
                   "flarerig: every batch committed before the cut is kept; run the same command again to finish\n");
    return report_error(r.error());
  }
  nlohmann::json j = {
      {"rig_uid", r->rig_uid},
      {"host", r->host},
      {"root", r->root},
      {"rows_sent", r->rows_sent},
      {"rows_written", r->rows_written},
      {"captures_written", r->captures_written},
      {"seconds", r->seconds},
      {"captures_per_second", r->seconds > 0 ? static_cast<double>(r->tables["capture"].sent) / r->seconds : 0.0}};
  for (const auto& [name, t] : r->tables) j["tables"][name] = {{"sent", t.sent}, {"written", t.written}};
  int code = 0;
  if (!a.files.empty()) {
    auto f = shared::copy_files(*local, r->rig_uid, a.files, [tty](std::int64_t done, std::int64_t total) {
      if (tty)
        std::fprintf(stderr, "\rsync: files %lld/%lld", static_cast<long long>(done), static_cast<long long>(total));
    });
    if (tty) std::fprintf(stderr, "\n");
    if (!f) return report_error(f.error());
    j["files"] = {{"dest", (std::filesystem::path(a.files) / r->rig_uid).string()},
                  {"copied", f->copied},
                  {"present", f->present},
                  {"bytes_copied", f->bytes_copied},
                  {"failed", f->failed}};
    if (!f->failed.empty()) code = 5;
  }
  if (a.json) {
    std::printf("%s\n", j.dump(2).c_str());
    return code;
  }
  std::printf("rig %s (%s:%s): %lld new or changed rows (%lld captures) of %lld sent in %.2f s\n", r->rig_uid.c_str(),
              r->host.c_str(), r->root.c_str(), static_cast<long long>(r->rows_written),
              static_cast<long long>(r->captures_written), static_cast<long long>(r->rows_sent), r->seconds);
  if (j.contains("files")) {
    std::printf("files in %s: %lld copied and verified, %lld already there\n",
                j["files"]["dest"].get<std::string>().c_str(),
                static_cast<long long>(j["files"]["copied"].get<std::int64_t>()),
                static_cast<long long>(j["files"]["present"].get<std::int64_t>()));
    for (const auto& m : j["files"]["failed"]) std::printf("FAILED   %s\n", m.get<std::string>().c_str());
  }
  return code;
}

}  // namespace

void add_catalog_sync_command(CLI::App* catalog, Action& action) {
  auto a = std::make_shared<SyncArgs>();
  auto* cmd = catalog->add_subcommand(
      "sync", "Push this rig's catalogue into the lab's shared PostgreSQL catalogue (idempotent, resumable)");
  cmd->add_option("--root", a->root, "Dataset root (holds catalog.sqlite)")->required();
  cmd->add_option(
         "--to", a->to,
         "The shared catalogue: postgresql://USER@HOST/DB (a Unix socket: postgresql://USER@/DB?host=/run/postgresql)")
      ->required();
  cmd->add_option(
      "--files", a->files,
      "Also copy every capture's file to DEST/<rig uid>/<path>, each verified by its SHA-256 after the copy");
  cmd->add_option("--batch", a->batch, "Rows per transaction (a cut connection loses at most one batch)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_flag("--moved", a->moved,
                "This rig's dataset root moved (or its host changed) since the last sync: record the new one");
  cmd->add_flag("--json", a->json, "JSON summary on stdout");
  cmd->footer(
      "Rows are keyed by this dataset root's rig id (catalog.sqlite: rig_identity), so rigs never collide. Running it "
      "twice\n"
      "writes nothing the second time; after a cut connection, running it again finishes from the last committed "
      "batch.\n"
      "Exit codes: 0 ok, 2 bad input (also: a copied dataset root claiming another rig's identity), 3 no catalogue,\n"
      "4 the shared catalogue is unreachable or busy with another sync of this rig, 5 a file failed its hash check.\n"
      "Examples:\n"
      "  flarerig catalog sync --root /data/rig1 --to postgresql://flarerig@labdb/flarerig\n"
      "  flarerig catalog sync --root /data/rig1 --to postgresql://flarerig@labdb/flarerig --files /lab/store --json");
  cmd->callback([&action, a] { action = [a] { return run_sync(*a); }; });
}

}  // namespace flarerig::cli
