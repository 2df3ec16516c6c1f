// What an export folder already holds (nothing, a previous flarerig export, or unrelated files), the
// settings that decide an exported file's bytes, and the manifest written in two steps around an export.
#pragma once
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"

namespace flarerig {

struct ExportFolder {
  bool empty = true;                     // missing or no entries
  bool previous_export = false;          // holds a flarerig manifest.json
  bool previous_complete = false;        // ... written at the end of a finished export
  nlohmann::json previous_settings;      // its encoding settings (see encoding_settings)
  std::set<std::string> previous_files;  // paths relative to the folder that it lists
  std::vector<std::string> unrelated;    // a few of the entries, when there is no manifest
};

Result<ExportFolder> inspect_export_folder(const std::filesystem::path& out);

// "png16, no crop" / "png8, crop 512 (cover) stride 512": for messages.
std::string describe_settings(const nlohmann::json& settings);

// Writes manifest.json through a temporary name and a rename (never half a manifest).
Status write_manifest(const std::filesystem::path& out, const nlohmann::json& manifest);

// Removes the files the previous manifest listed that this export does not (they would otherwise be
// picked up by loaders that glob input/ and gt/); only plain relative paths inside `out`. Returns how many.
int remove_stale_files(const std::filesystem::path& out, const std::set<std::string>& previous,
                       const std::set<std::string>& current);

}  // namespace flarerig
