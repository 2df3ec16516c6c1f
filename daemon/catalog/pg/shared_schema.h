// The shared (lab) catalogue's schema on PostgreSQL: the tables of schema/*.sql with the rig identity in
// every key, applied in order and tracked in flarerig_schema, under a lock so rigs that sync at once do not
// race to create it.
#pragma once
#include <string_view>
#include <vector>

#include "daemon/catalog/pg/pg_connection.h"
#include "drivers/core/error.h"

namespace flarerig::shared {

struct SharedMigration {
  int version;
  std::string_view name;
  std::string_view sql;
};

// The PostgreSQL dialect of the catalogue, one entry per shared schema version (append-only, like schema/).
const std::vector<SharedMigration>& shared_migrations();

// Applies every migration above the database's version; refuses a database from a newer flarerig.
Status migrate_shared(pg::Connection& conn);

// The version this flarerig writes and reads.
int shared_schema_version();

}  // namespace flarerig::shared
