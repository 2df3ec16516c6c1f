#include "daemon/engine/session_log.h"

#include <nlohmann/json.hpp>

namespace flarerig {

Status commit_abort(Catalog& catalog, RowId session_id, const std::string& reason, const std::function<Status()>& save_state) {
  auto tx = Transaction::begin(catalog.db());
  if (!tx) return std::unexpected(tx.error());
  if (auto s = catalog.end_session(session_id, "aborted", reason); !s) return s;
  if (auto s = save_state(); !s) return s;
  if (auto e = catalog.append_event(session_id, "aborted", nlohmann::json{{"reason", reason}}.dump()); !e) return std::unexpected(e.error());
  return tx->commit();
}

void record_suspend(Catalog& catalog, RowId session_id, const Error& fault, const std::function<Status()>& save_state) {
  (void)save_state();
  (void)catalog.append_event(session_id, "suspended", nlohmann::json{{"error", fault.describe()}}.dump());
}

}  // namespace flarerig
