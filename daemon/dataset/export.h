// Export pairs for training: a tree Flare7K/BasicSR-style loaders read directly (input/ and gt/ with
// matching names, one GT reused for its many flare shots) or a pairs.csv pointing into the dataset,
// plus manifest.json with where every file came from. Idempotent; names never come from free text.
#pragma once
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "daemon/catalog/queries.h"

namespace flarerig {

// What each --format writes, and who can read it (the --help text and the manifest say the same).
inline constexpr const char* kExportFormats =
    "png8 (default: 8-bit sRGB, what Flare7K's loaders and evaluate.py read), png16-srgb (16-bit sRGB: not for "
    "Flare7K's code, "
    "which reads only the high byte of each value through PIL -- truncated, up to 1 below png8), png16 (16-bit linear "
    "light, "
    "flarerig's own files; hard links when the dataset's frames are PNG), tiff (16-bit linear)";

// The flare7k layout also writes mask/<name>.png: Flare7K's colour code (light source RGB [0,0,255], glare
// [255,255,0], streak [255,0,0]) from the pair's light-source, glare and streak masks (flare7k_masks.h).
struct ExportOptions {
  std::string layout = "flare7k";  // flare7k | pairs-csv
  std::filesystem::path out;
  PairFilter filter;                  // default: accepted pairs
  bool copy = false;                  // default: hard links where possible (same filesystem), else copies
  std::string format = "png8";        // png8 (8-bit sRGB, what Flare7K's code reads) | png16-srgb (16-bit sRGB) |
                                      // png16 (16-bit linear) | tiff (16-bit linear); see kExportFormats
  int crop = 0, stride = 0;           // crop > 0: tiles of crop x crop every stride px (stride 0 = crop)
  std::string crop_policy = "cover";  // cover | drop: what happens to the remainder (export_tiles.h)
  bool force = false;                 // write into a folder that holds other files than a flarerig export, or
                                      // re-encode a previous export made with other settings (format, crop...)
};

struct ExportReport {
  int pairs = 0, files_linked = 0, files_written = 0, files_unchanged = 0;
  int files_removed = 0;                // listed by the previous export's manifest, not by this one
  std::vector<std::string> crop_notes;  // per frame size: tiles, overlap or px dropped
  std::vector<std::string> warnings;    // e.g. a --format Flare7K's own code misreads
  std::filesystem::path manifest;
};

Result<ExportReport> export_pairs(Catalog& catalog, const ExportOptions& options);

// Where the rows' files are: one dataset root (export_pairs) or every rig's, through the shared catalogue
// (export_shared.h). The export refuses to write inside any of `roots`.
struct PairFileSource {
  std::vector<std::filesystem::path> roots;  // absolute, canonical
  // The file a row's "gt_path" / "flare_path" names; an error (missing, hash mismatch) stops the export.
  std::function<Result<std::filesystem::path>(const nlohmann::json& row, const char* path_key)> resolve;
  std::function<std::string(const nlohmann::json& row)> name;  // unique per pair across the rows
  nlohmann::json manifest = nlohmann::json::object();          // merged into manifest.json: where the pairs came from
};

// The export of pairs already queried (table_to_json rows of query_pairs / query_shared_pairs).
Result<ExportReport> export_pair_rows(const nlohmann::json& rows, const PairFileSource& source,
                                      const ExportOptions& options);

// s0001_sc02_d01_oil_000123: the name a pair's files get in every export and that `eval` looks for.
std::string export_name(const nlohmann::json& pair_row);

}  // namespace flarerig
