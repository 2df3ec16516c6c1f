// Crash-safe file placement: a file written under a temporary name becomes durable under its final name.
#pragma once
#include <filesystem>

#include "drivers/core/error.h"

namespace flarerig {

// Temporary name in the same directory as `final_path` (so rename is atomic): ".<name>.part".
std::filesystem::path temp_path_for(const std::filesystem::path& final_path);

// fsync(temp) -> rename(temp, final) -> fsync(directory). Refuses to overwrite an existing final file.
Status make_durable(const std::filesystem::path& temp, const std::filesystem::path& final_path);

Status fsync_path(const std::filesystem::path& path);

}  // namespace flarerig
