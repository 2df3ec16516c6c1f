// Schema migrations: embedded SQL applied in order, tracked by PRAGMA user_version.
#pragma once
#include <string_view>
#include <vector>

#include "daemon/catalog/sqlite.h"

namespace flarerig {

struct Migration {
  int version;
  std::string_view name;
  std::string_view sql;
};

// "FLRG" — written to PRAGMA application_id so `file(1)` and flarerig recognise a catalogue.
inline constexpr std::int64_t kCatalogApplicationId = 0x464C5247;

const std::vector<Migration>& embedded_migrations();

// Sets WAL, foreign keys, application_id; applies every migration above user_version, each in its own
// transaction. Refuses a database from a newer flarerig or one that belongs to another application.
Status migrate(Database& db, const std::vector<Migration>& migrations = embedded_migrations());

// Connection pragmas every flarerig connection uses (foreign keys on, busy timeout).
Status configure_connection(Database& db);

}  // namespace flarerig
