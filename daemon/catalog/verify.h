// Integrity of a dataset: re-hash every catalogued file (in parallel), find missing, altered and orphan
// files, run SQLite's integrity and foreign-key checks. Reads only; never changes or deletes anything.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct VerifyReport {
  std::int64_t files_checked = 0, bytes_hashed = 0;
  double seconds = 0;
  std::vector<std::string> missing;   // catalogued, not on disk
  std::vector<std::string> altered;   // on disk, SHA-256 differs from the catalogue
  std::vector<std::string> orphans;   // under sessions/, calibrations/*/frames/ or fused/, not catalogued
  std::vector<std::string> database;  // integrity_check / foreign_key_check findings
  bool ok() const { return missing.empty() && altered.empty() && orphans.empty() && database.empty(); }
  nlohmann::json to_json() const;
};

// progress(done, total, bytes) is called from the calling thread every ~0.2 s.
Result<VerifyReport> verify_dataset(Catalog& catalog, unsigned threads,
                                    const std::function<void(std::int64_t, std::int64_t, std::int64_t)>& progress = {});

}  // namespace flarerig
