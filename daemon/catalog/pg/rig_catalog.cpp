// A rig's catalogue on the lab's PostgreSQL server (docs/lab.md "A rig on PostgreSQL").
//
// The rows are the shared catalogue's own (schema migrated by SharedCatalog::open), keyed by the rig's uid.
// The rig sees them through a schema of its own, rig_<uid>, holding one auto-updatable view per shared
// table: the same name and columns as the SQLite table (rig_uid last, defaulting to the rig's uid), rows
// limited to the rig WITH CHECK OPTION, ids from per-rig sequences. search_path = rig_<uid>, public; so
// the catalogue code's SQL, every query and every integrity rule (CHECKs, foreign keys, the append-only
// triggers on the tables underneath) run unchanged, in the dialect pg_dialect.h turns them into.
#include <algorithm>
#include <cstdlib>
#include <map>
#include <regex>
#include <set>
#include <vector>

#include <fmt/format.h>

#include "daemon/catalog/catalog_location.h"
#include "daemon/catalog/pg/pg_database.h"
#include "daemon/catalog/pg/text_rows.h"
#include "daemon/catalog/pg/rig_identity.h"
#include "daemon/catalog/pg/rig_reader.h"
#include "daemon/catalog/pg/shared_catalog.h"
#include "daemon/catalog/pg/shared_schema.h"

namespace flarerig {
namespace {

// Serialises first opens (registering a rig, making its views) across processes and machines.
constexpr std::int64_t kRigViewsLock = 0x464C5256;  // "FLRV"
// Tables of the shared catalogue that are not a rig's: which rigs exist, and how far their syncs got.
const std::set<std::string, std::less<>> kLabTables = {"rig_root", "sync_state"};

std::string url_without_password(const std::string& url) {
  static const std::regex password(R"(^(postgres(?:ql)?://[^:/@?]*):[^@]*@)");  // an '@' in a password is %40
  return std::regex_replace(url, password, "$1:***@");
}

std::string canonical_root(const std::filesystem::path& root) {
  std::error_code ec;
  auto p = std::filesystem::weakly_canonical(std::filesystem::absolute(root), ec);
  return ec ? std::filesystem::absolute(root).string() : p.string();
}

std::string views_marker() {
  return fmt::format("flarerig rig views, shared schema {}", shared::shared_schema_version());
}

using pg::rows_of;

// The rig's views, sequences and identity, (re)made for the current shared schema.
Status make_rig_views(Database& db, const std::string& schema, const std::string& uid) {
  auto columns =
      rows_of(db,
              "SELECT table_name, column_name FROM information_schema.columns WHERE table_schema = 'public'"
              " AND table_name IN (SELECT table_name FROM information_schema.columns WHERE table_schema = 'public'"
              " AND column_name = 'rig_uid') ORDER BY table_name, ordinal_position");
  if (!columns) return std::unexpected(columns.error());
  std::map<std::string, std::vector<std::string>> tables;
  for (const auto& r : *columns)
    if (!kLabTables.contains(r[0]) && r[1] != "rig_uid") tables[r[0]].push_back(r[1]);
  if (auto s = db.exec(fmt::format("CREATE SCHEMA IF NOT EXISTS {}", schema)); !s) return s;
  for (const auto& [table, cols] : tables) {
    std::string list;
    for (const auto& c : cols) list += c + ", ";
    const bool has_id = std::find(cols.begin(), cols.end(), "id") != cols.end();
    std::string ddl = fmt::format(
        "DROP VIEW IF EXISTS {0}.{1};"
        "CREATE VIEW {0}.{1} AS SELECT {2}rig_uid FROM public.{1} WHERE rig_uid = '{3}'::uuid WITH CASCADED CHECK "
        "OPTION;"
        "ALTER VIEW {0}.{1} ALTER COLUMN rig_uid SET DEFAULT '{3}'::uuid;",
        schema, table, list, uid);
    if (has_id)
      ddl += fmt::format(
          "CREATE SEQUENCE IF NOT EXISTS {0}.{1}_id_seq;"
          "SELECT setval('{0}.{1}_id_seq', coalesce((SELECT max(id) FROM public.{1} WHERE rig_uid = '{2}'::uuid), 0) + "
          "1, false);"
          "ALTER VIEW {0}.{1} ALTER COLUMN id SET DEFAULT nextval('{0}.{1}_id_seq');",
          schema, table, uid);
    if (auto s = db.exec(ddl); !s)
      return fail(s.error().code, "making the rig's view of " + table + ": " + s.error().message);
  }
  // SQLite's rig_identity table: here the rig's row of rig_root.
  if (auto s = db.exec(
          fmt::format("DROP VIEW IF EXISTS {0}.rig_identity;"
                      "CREATE VIEW {0}.rig_identity AS SELECT 1::bigint AS id, rig_uid::text AS uid,"
                      " to_char(first_synced_at AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS\"Z\"') AS created_at"
                      " FROM public.rig_root WHERE rig_uid = '{1}'::uuid;"
                      "COMMENT ON SCHEMA {0} IS '{2}'",
                      schema, uid, views_marker()));
      !s)
    return s;
  // Views made again (a schema upgrade) lose their grants: the rig's reader (rig_reader.h) gets them back.
  const std::string reader = reader_role_of(schema);
  auto has_reader = rows_of(db, "SELECT 1 FROM pg_roles WHERE rolname = ?1", reader);
  if (!has_reader) return std::unexpected(has_reader.error());
  if (!has_reader->empty())
    if (auto s = db.exec(fmt::format(
            "GRANT USAGE ON SCHEMA {0} TO {1}; GRANT SELECT ON ALL TABLES IN SCHEMA {0} TO {1}", schema, reader));
        !s)
      return s;
  return {};
}

Result<Catalog> open_on_postgres(const CatalogLocation& where, bool read_only) {
  if (!shared::is_postgres_url(where.url))
    return fail(ErrorCode::BadInput,
                "--catalog takes a postgresql:// URL, not '" + url_without_password(where.url) + "'");
  if (!read_only) {  // the shared schema, migrated (idempotent, safe beside other rigs)
    auto shared = shared::SharedCatalog::open(where.url);
    if (!shared) return std::unexpected(shared.error());
  }
  auto db = Database::open_postgres(where.url, read_only ? Database::Mode::ReadOnly : Database::Mode::ReadWrite);
  if (!db) return std::unexpected(db.error());
  const std::string root = canonical_root(where.root), host = shared::this_host();

  auto tx = Transaction::begin(*db);
  if (!tx) return std::unexpected(tx.error());
  if (!read_only) {
    if (auto s = rows_of(*db, "SELECT pg_advisory_xact_lock(?1)", kRigViewsLock); !s) return std::unexpected(s.error());
  }
  auto known =
      rows_of(*db, "SELECT rig_uid::text FROM rig_root WHERE host = ?1 AND root = ?2 ORDER BY first_synced_at LIMIT 1",
              host, root);
  if (!known) {
    if (known.error().message.find("rig_root") != std::string::npos)
      return fail(ErrorCode::NotFound, "no flarerig catalogue on " + url_without_password(where.url) + " yet");
    return std::unexpected(known.error());
  }
  std::string uid;
  if (!known->empty()) {
    uid = (*known)[0][0];
  } else if (read_only) {
    return fail(ErrorCode::NotFound, fmt::format("no catalogue for {} (host {}) on {}: flarerigd or a writing command "
                                                 "with --catalog registers the root on its first open",
                                                 root, host, url_without_password(where.url)));
  } else {
    auto made = rows_of(
        *db, "INSERT INTO rig_root(rig_uid, host, root) VALUES (gen_random_uuid(), ?1, ?2) RETURNING rig_uid::text",
        host, root);
    if (!made) return std::unexpected(made.error());
    uid = (*made)[0][0];
  }
  const std::string schema = "rig_" + std::regex_replace(uid, std::regex("-"), "");
  auto marker = rows_of(
      *db, "SELECT coalesce(obj_description(oid, 'pg_namespace'), '') FROM pg_namespace WHERE nspname = ?1", schema);
  if (!marker) return std::unexpected(marker.error());
  const bool current = !marker->empty() && (*marker)[0][0] == views_marker();
  if (!current) {
    if (read_only)
      return fail(ErrorCode::BadInput,
                  fmt::format("the catalogue of {} on {} is not ready for this flarerig (its views are "
                              "missing or older): open it once with flarerigd or `flarerig catalog migrate --catalog`",
                              root, url_without_password(where.url)));
    if (auto s = make_rig_views(*db, schema, uid); !s) return std::unexpected(s.error());
  }
  if (auto s = tx->commit(); !s) return std::unexpected(s.error());

  // One writer of this rig at a time, as SQLite's BEGIN IMMEDIATE on catalog.sqlite: the key from its uid.
  std::optional<std::int64_t> writer_lock;
  if (!read_only) writer_lock = static_cast<std::int64_t>(std::stoull(schema.substr(4, 15), nullptr, 16));
  if (auto s = pg::enter_rig_schema(*db, schema, true, writer_lock); !s) return std::unexpected(s.error());
  return Catalog::adopt(std::move(*db), where.root);
}

}  // namespace

CatalogLocation rig_catalog_at(const std::filesystem::path& root) {
  const char* url = std::getenv("FLARERIG_CATALOG");
  return {root, url ? url : ""};
}

std::string CatalogLocation::describe() const {
  if (!on_postgres()) return (root / Catalog::kFileName).string();
  return root.string() + " on " + url_without_password(url);
}

Result<Catalog> open_catalog(const CatalogLocation& where) {
  if (!where.on_postgres()) return Catalog::open(where.root);
  std::error_code ec;
  std::filesystem::create_directories(where.root, ec);
  if (ec) return fail(ErrorCode::Io, "cannot create dataset root " + where.root.string() + ": " + ec.message());
  return open_on_postgres(where, false);
}

Result<Catalog> open_catalog_read_only(const CatalogLocation& where) {
  if (!where.on_postgres()) return Catalog::open_read_only(where.root);
  return open_on_postgres(where, true);
}

}  // namespace flarerig
