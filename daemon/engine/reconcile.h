// Crash recovery on start: make disk and catalogue agree without deleting anything. Files under
// sessions/ that no capture row names (a crash between rename and commit, or a leftover temporary
// download) move to quarantine/<time>/...; rows whose file is gone are marked 'missing'. Both are logged
// as events and reported.
#pragma once
#include <string>
#include <vector>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct ReconcileReport {
  std::vector<std::string> quarantined;  // relative paths, as they were under sessions/
  std::vector<std::string> missing;      // relative paths of rows whose file is gone
  std::string quarantine_dir;            // relative to the root, empty when nothing moved
};

Result<ReconcileReport> reconcile_dataset(Catalog& catalog);

}  // namespace flarerig
