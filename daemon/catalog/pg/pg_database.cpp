// The PostgreSQL engine: opening a connection, the schema version, a rig's schema of views.
#include "daemon/catalog/pg/pg_database.h"

#include <fmt/format.h>

namespace flarerig {

Result<Database> Database::open_postgres(const std::string& url, Mode mode) {
  auto c = pg::Connection::connect(url);
  if (!c) return std::unexpected(c.error());
  if (mode == Mode::ReadOnly) {
    if (auto s = (*c)->set_session("SET default_transaction_read_only = on"); !s) return std::unexpected(s.error());
  }
  return Database(std::make_unique<pg::PostgresDatabase>(std::move(*c)));
}

namespace pg {

Result<std::int64_t> PostgresDatabase::schema_version() {
  Query q(*conn_, "SELECT max(version) FROM flarerig_schema");
  auto row = q.step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return fail(ErrorCode::NotFound, "flarerig_schema has no row");
  return q.column_int(0);
}

Status enter_rig_schema(Database& db, const std::string& schema, bool and_public,
                        std::optional<std::int64_t> writer_lock) {
  auto* pg = dynamic_cast<PostgresDatabase*>(&db.backend());
  if (!pg) return fail(ErrorCode::Internal, "a rig's schema of views is a PostgreSQL catalogue's");
  Connection& c = pg->connection();
  if (auto s = c.set_session(fmt::format("SET search_path = {}{}", schema, and_public ? ", public" : "")); !s) return s;
  Query q(c, "SELECT table_name FROM information_schema.columns WHERE table_schema = ?1 AND column_name = 'id'");
  q.bind_text(1, schema);
  for (;;) {
    auto row = q.step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    c.id_tables().insert(q.column_text(0));
  }
  if (writer_lock) c.set_writer_lock(*writer_lock);
  return {};
}

}  // namespace pg
}  // namespace flarerig
