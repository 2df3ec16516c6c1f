// Applies embedded migrations; each one and its user_version bump commit together.
#include "daemon/catalog/migrations.h"

#include <string>

namespace flarerig {

Status configure_connection(Database& db) { return db.exec("PRAGMA foreign_keys = ON"); }

Status migrate(Database& db, const std::vector<Migration>& migrations) {
  if (auto s = configure_connection(db); !s) return s;
  auto app = db.query_int("PRAGMA application_id");
  if (!app) return std::unexpected(app.error());
  auto version = db.query_int("PRAGMA user_version");
  if (!version) return std::unexpected(version.error());
  auto tables = db.query_int("SELECT count(*) FROM sqlite_schema");
  if (!tables) return std::unexpected(tables.error());
  if (*app != 0 && *app != kCatalogApplicationId)
    return fail(ErrorCode::BadInput,
                "this SQLite file belongs to another application (application_id " + std::to_string(*app) + ")");
  if (*app == 0 && *tables > 0)
    return fail(ErrorCode::BadInput, "this SQLite file has tables but is not a flarerig catalogue");
  const int latest = migrations.empty() ? 0 : migrations.back().version;
  if (*version > latest)
    return fail(ErrorCode::BadInput, "catalogue schema version " + std::to_string(*version) +
                                         " is newer than this flarerig understands (" + std::to_string(latest) + ")");
  if (auto s = db.exec("PRAGMA journal_mode = WAL"); !s) return s;
  if (*app == 0) {
    if (auto s = db.exec("PRAGMA application_id = " + std::to_string(kCatalogApplicationId)); !s) return s;
  }
  for (const auto& m : migrations) {
    if (m.version <= *version) continue;
    auto tx = Transaction::begin(db);
    if (!tx) return std::unexpected(tx.error());
    if (auto s = db.exec(m.sql); !s)
      return fail(ErrorCode::Internal, "migration " + std::string(m.name) + " failed: " + s.error().message);
    if (auto s = db.exec("PRAGMA user_version = " + std::to_string(m.version)); !s) return s;
    if (auto s = tx->commit(); !s) return s;
  }
  return {};
}

}  // namespace flarerig
