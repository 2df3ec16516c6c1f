// Where a dataset root keeps its captures: every file under sessions/ and under calibrations/cNNNN/frames/
// (a run's reports sit beside frames/ and are not captures), and the reflective pairs' files under fused/.
// Reconcile and verify list orphans from here.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig {

// Paths relative to `root`, generic form, in directory order.
Result<std::vector<std::string>> capture_files_on_disk(const std::filesystem::path& root);

// Every file under fused/: the reflective pairs' fused views, supports and reports (not captures; verify
// hashes them, reconcile leaves them alone — a fusion runs outside the daemon).
Result<std::vector<std::string>> fused_files_on_disk(const std::filesystem::path& root);

}  // namespace flarerig
