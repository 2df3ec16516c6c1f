// A connection to the shared (lab) catalogue on PostgreSQL: opened from a postgresql:// URL, schema
// migrated on open, libpqxx exceptions turned into Error values at this boundary.
#pragma once
#include <functional>
#include <memory>
#include <string>

#include <pqxx/pqxx>

#include "drivers/core/error.h"

namespace flarerig::shared {

// postgresql:// or postgres:// (libpq's URI form; a Unix socket directory goes in ?host=/dir).
bool is_postgres_url(const std::string& s);

// The error for a libpqxx exception: Disconnected (retryable) for a lost connection, BadInput for a
// constraint the data broke, Internal otherwise.
Error pg_error(const std::exception& e, const std::string& context);

class SharedCatalog {
 public:
  // Connects and applies the shared schema migrations (idempotent; safe while other rigs connect).
  static Result<SharedCatalog> open(const std::string& url);
  pqxx::connection& conn() { return *conn_; }

  // Runs f(work) in one transaction and commits; any libpqxx exception becomes an Error.
  Status in_transaction(const std::string& context, const std::function<void(pqxx::work&)>& f);

 private:
  explicit SharedCatalog(std::unique_ptr<pqxx::connection> c) : conn_(std::move(c)) {}
  std::unique_ptr<pqxx::connection> conn_;
};

}  // namespace flarerig::shared
