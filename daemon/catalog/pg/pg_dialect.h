// The catalogue's SQL is written once, in SQLite's dialect. This is the one place that turns it into
// PostgreSQL's for a rig catalogue on a PostgreSQL server (docs/lab.md "A rig on PostgreSQL"):
//   ?N and ?            -> $N (outside string literals and quoted names)
//   INSERT OR IGNORE    -> INSERT ... ON CONFLICT DO NOTHING
//   INSERT INTO t(...)  -> ... RETURNING id, when t has an id column: Database::last_insert_id() reads it
//   group_concat(x, s)  -> string_agg(x::text, s)
//   AND +column         -> AND column (SQLite's "not this index" hint)
//   BEGIN IMMEDIATE     -> BEGIN
// Anything else SQLite-only (PRAGMA, sqlite_schema) is refused by the server with its own message.
// Placeholders are found outside '...' literals, "..." names and comments; the keyword rewrites (INSERT
// heads, ON CONFLICT, RETURNING, group_concat, unary +) assume the words do not occur inside literals,
// which holds for every statement the catalogue runs (PgDialect tests pin them).
#pragma once
#include <set>
#include <string>
#include <string_view>

namespace flarerig::pg {

struct TranslatedSql {
  std::string text;
  int parameters = 0;            // the highest $N
  bool returns_id = false;       // RETURNING id was appended: its row is the insert id, not a result row
  std::string prepared_name;     // set by Connection::translated(): a server-side prepared statement
  bool begin_immediate = false;  // "BEGIN" from SQLite's BEGIN IMMEDIATE (the writer's lock: pg_connection.h)
};

TranslatedSql to_postgres(std::string_view sqlite_sql, const std::set<std::string, std::less<>>& id_tables);

}  // namespace flarerig::pg
