// Export pairs for training: a tree Flare7K/BasicSR-style loaders read directly (input/ and gt/ with
// matching names, one GT reused for its many flare shots) or a pairs.csv pointing into the dataset,
// plus manifest.json with where every file came from. Idempotent; names never come from free text.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "daemon/catalog/queries.h"

namespace flarerig {

struct ExportOptions {
  std::string layout = "flare7k";   // flare7k | pairs-csv
  std::filesystem::path out;
  PairFilter filter;                // default: accepted pairs
  bool copy = false;                // default: hard links where possible (same filesystem), else copies
  std::string format = "png16";     // png16 (linear) | png8 (sRGB) | tiff (16-bit linear)
  int crop = 0, stride = 0;         // crop > 0: tiles of crop x crop every stride px (stride 0 = crop)
  std::string crop_policy = "cover"; // cover | drop: what happens to the remainder (export_tiles.h)
  bool force = false;               // write into a folder that holds other files than a flarerig export, or
                                    // re-encode a previous export made with other settings (format, crop...)
};

struct ExportReport {
  int pairs = 0, files_linked = 0, files_written = 0, files_unchanged = 0;
  int files_removed = 0;            // listed by the previous export's manifest, not by this one
  std::vector<std::string> crop_notes;  // per frame size: tiles, overlap or px dropped
  std::filesystem::path manifest;
};

Result<ExportReport> export_pairs(Catalog& catalog, const ExportOptions& options);

// s0001_sc02_d01_oil_000123: the name a pair's files get in every export and that `eval` looks for.
std::string export_name(const nlohmann::json& pair_row);

}  // namespace flarerig
