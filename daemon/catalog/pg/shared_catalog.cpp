// Connection, errors and transactions for the shared catalogue.
#include "daemon/catalog/pg/shared_catalog.h"

#include "daemon/catalog/pg/shared_schema.h"

namespace flarerig::shared {
namespace {

Error in_context(const Error& e, const std::string& context) {
  return {e.code, context + ": " + e.message, e.retryable};
}

}  // namespace

bool is_postgres_url(const std::string& s) { return s.starts_with("postgresql://") || s.starts_with("postgres://"); }

Result<SharedCatalog> SharedCatalog::open(const std::string& url) {
  if (!is_postgres_url(url))
    return fail(ErrorCode::BadInput, "a shared catalogue is a postgresql:// URL, not '" + url + "'");
  auto c = pg::Connection::connect(url);
  if (!c) return fail(ErrorCode::Disconnected, "cannot connect to the shared catalogue: " + c.error().message, true);
  if (auto s = migrate_shared(**c); !s) return std::unexpected(s.error());
  return SharedCatalog(std::move(*c));
}

Status SharedCatalog::check_pinned(const std::string& context) const {
  if (pinned_ && conn_->server_sessions() != *pinned_)
    return fail(ErrorCode::Disconnected,
                context +
                    ": the connection to the shared catalogue was re-opened, and the lock its old session "
                    "held went with it; run it again (what was committed is kept)",
                true);
  return {};
}

Status SharedCatalog::in_transaction(const std::string& context, const std::function<Status(SharedTransaction&)>& f) {
  if (auto s = check_pinned(context); !s) return s;
  if (auto s = conn_->exec("BEGIN"); !s) return std::unexpected(in_context(s.error(), context));
  if (auto s = check_pinned(context); !s) {  // BEGIN itself may have re-opened it
    (void)conn_->exec("ROLLBACK");           // nothing ran in it; the pinned failure is the one to report
    return s;
  }
  SharedTransaction tx(*conn_);
  if (auto s = f(tx); !s) {
    (void)conn_->exec("ROLLBACK");  // the failure of f is the one to report; a lost connection ends it anyway
    return std::unexpected(in_context(s.error(), context));
  }
  if (auto s = conn_->exec("COMMIT"); !s) {
    (void)conn_->exec("ROLLBACK");  // after a failed COMMIT the transaction is over or aborted: this only closes it
    return std::unexpected(in_context(s.error(), context));
  }
  return {};
}

Result<pg::NativeResult> SharedCatalog::query(const std::string& context, std::string_view sql,
                                              const pg::NativeParams& params) {
  pg::NativeResult out;
  auto s = in_transaction(context, [&](SharedTransaction& tx) -> Status {
    auto r = tx.exec(sql, params);
    if (!r) return std::unexpected(r.error());
    out = std::move(*r);
    return {};
  });
  if (!s) return std::unexpected(s.error());
  return out;
}

}  // namespace flarerig::shared
