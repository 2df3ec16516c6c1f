// `catalog sync`: pushes a rig's SQLite catalogue into the shared one. Reads one consistent snapshot of
// the SQLite file (a running flarerigd keeps writing), then table by table in key order, in batches: each
// batch is one PostgreSQL transaction that also moves the table's resume mark, so a cut connection loses
// at most the batch in flight and the next sync starts where the last commit left off. Rows are keyed by
// (rig uid, local id) and inserted with ON CONFLICT, so running it twice duplicates nothing; the few
// rows SQLite updates in place (session status, capture status, progress, calibration runs and points)
// are re-sent and updated where they differ.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "daemon/catalog/catalog.h"
#include "daemon/catalog/pg/shared_catalog.h"

namespace flarerig::shared {

struct SyncOptions {
  int batch_keys = 2000;  // local ids per transaction
  bool moved = false;     // the rig's root moved (or the host changed): accept and record the new one
};

struct TableSync {
  std::int64_t sent = 0;     // rows read from SQLite and sent
  std::int64_t written = 0;  // rows the shared catalogue inserted or changed (0 on a repeated sync)
};

struct SyncReport {
  std::string rig_uid, host, root;
  std::map<std::string, TableSync> tables;  // by table name
  std::int64_t captures_written = 0, rows_written = 0, rows_sent = 0;
  double seconds = 0;
};

// (table, rows done in it, rows to do in it) after every committed batch.
using SyncProgress = std::function<void(const std::string& table, std::int64_t done, std::int64_t total)>;

Result<SyncReport> sync_catalog(Catalog& local, SharedCatalog& shared, const SyncOptions& options = {},
                                const SyncProgress& progress = {});

}  // namespace flarerig::shared
