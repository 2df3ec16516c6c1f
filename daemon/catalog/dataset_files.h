// Where a dataset root keeps its captures: every file under sessions/ and under calibrations/cNNNN/frames/
// (a run's reports sit beside frames/ and are not captures). Reconcile and verify list orphans from here.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig {

// Paths relative to `root`, generic form, in directory order.
Result<std::vector<std::string>> capture_files_on_disk(const std::filesystem::path& root);

}  // namespace flarerig
