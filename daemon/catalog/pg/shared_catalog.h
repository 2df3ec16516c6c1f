// A connection to the shared (lab) catalogue on PostgreSQL: opened from a postgresql:// URL, schema
// migrated on open; its SQL is PostgreSQL's own, run on the one libpq connection class of the catalogue
// (pg_connection.h, pg_native_query.h), errors as values.
#pragma once
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "daemon/catalog/pg/pg_native_query.h"
#include "drivers/core/error.h"

namespace flarerig::shared {

// postgresql:// or postgres:// (libpq's URI form; a Unix socket directory goes in ?host=/dir).
bool is_postgres_url(const std::string& s);

// The statements of one SharedCatalog::in_transaction.
class SharedTransaction {
 public:
  explicit SharedTransaction(pg::Connection& c) : conn_(c) {}
  Result<pg::NativeResult> exec(std::string_view sql, const pg::NativeParams& params = {}) {
    return pg::run_native(conn_, sql, params);
  }

 private:
  pg::Connection& conn_;
};

class SharedCatalog {
 public:
  // Connects and applies the shared schema migrations (idempotent; safe while other rigs connect).
  static Result<SharedCatalog> open(const std::string& url);
  pg::Connection& conn() { return *conn_; }
  // Pins the current server session: from here on every transaction fails (Disconnected) once the
  // connection has been re-opened, because what the session held (a sync's advisory lock) went with it.
  void pin_session() { pinned_ = conn_->server_sessions(); }
  void unpin_session() { pinned_.reset(); }

  // Runs f in one transaction and commits; a failure of f or of the COMMIT rolls back and comes back with
  // `context` in front of its message.
  Status in_transaction(const std::string& context, const std::function<Status(SharedTransaction&)>& f);
  // One query in a transaction of its own (the rows of one snapshot).
  Result<pg::NativeResult> query(const std::string& context, std::string_view sql, const pg::NativeParams& params = {});

 private:
  explicit SharedCatalog(std::unique_ptr<pg::Connection> c) : conn_(std::move(c)) {}
  std::unique_ptr<pg::Connection> conn_;
  std::optional<std::uint64_t> pinned_;
  Status check_pinned(const std::string& context) const;
};

}  // namespace flarerig::shared
