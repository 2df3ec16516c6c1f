// Connection, error translation and transactions for the shared catalogue.
#include "daemon/catalog/pg/shared_catalog.h"

#include "daemon/catalog/pg/shared_schema.h"

namespace flarerig::shared {

bool is_postgres_url(const std::string& s) { return s.starts_with("postgresql://") || s.starts_with("postgres://"); }

Error pg_error(const std::exception& e, const std::string& context) {
  if (dynamic_cast<const pqxx::broken_connection*>(&e) || dynamic_cast<const pqxx::in_doubt_error*>(&e))
    return {ErrorCode::Disconnected, context + ": the connection to the shared catalogue was lost (" + e.what() + ")",
            true};
  if (dynamic_cast<const pqxx::integrity_constraint_violation*>(&e) || dynamic_cast<const pqxx::data_exception*>(&e))
    return {ErrorCode::BadInput, context + ": " + e.what(), false};
  if (const auto* s = dynamic_cast<const pqxx::sql_error*>(&e);
      s && s->sqlstate().starts_with("57P"))  // admin shutdown
    return {ErrorCode::Disconnected, context + ": the shared catalogue server went away (" + e.what() + ")", true};
  return {ErrorCode::Internal, context + ": " + e.what(), false};
}

Result<SharedCatalog> SharedCatalog::open(const std::string& url) {
  if (!is_postgres_url(url))
    return fail(ErrorCode::BadInput, "a shared catalogue is a postgresql:// URL, not '" + url + "'");
  std::unique_ptr<pqxx::connection> c;
  try {
    c = std::make_unique<pqxx::connection>(url);
  } catch (const std::exception& e) {
    return fail(ErrorCode::Disconnected, std::string("cannot connect to the shared catalogue: ") + e.what(), true);
  }
  if (auto s = migrate_shared(*c); !s) return std::unexpected(s.error());
  return SharedCatalog(std::move(c));
}

Status SharedCatalog::in_transaction(const std::string& context, const std::function<void(pqxx::work&)>& f) {
  try {
    pqxx::work tx(*conn_);
    f(tx);
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return std::unexpected(pg_error(e, context));
  }
}

}  // namespace flarerig::shared
