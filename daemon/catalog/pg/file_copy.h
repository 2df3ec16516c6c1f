// `catalog sync --files DEST`: every capture's file copied to shared storage as DEST/<rig uid>/<path>,
// written under a temporary name, fsynced, hashed, and renamed into place only when its SHA-256 is the
// catalogue's. A file already in place is not copied again (it was verified before it got its name).
#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "daemon/catalog/catalog.h"

namespace flarerig::shared {

struct FileCopyReport {
  std::int64_t copied = 0, present = 0, bytes_copied = 0;
  std::vector<std::string> failed;  // "path: why" (missing source, hash mismatch, I/O error)
};

Result<FileCopyReport> copy_files(Catalog& local, const std::string& rig_uid, const std::filesystem::path& dest,
                                  const std::function<void(std::int64_t done, std::int64_t total)>& progress = {});

}  // namespace flarerig::shared
