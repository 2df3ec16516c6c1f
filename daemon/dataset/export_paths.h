// Where an export may write (#16.11): every output path, symlinks resolved, lands inside the export folder
// and outside the dataset root. `OUT/gt` made a symlink into a scene folder must not make export link or
// write files into the dataset (verify would find orphans), nor make a stale-file cleanup delete its files.
#pragma once
#include <filesystem>

#include "drivers/core/error.h"

namespace flarerig {

// Whether `p` is `dir` or below it (both already canonical).
bool path_within(const std::filesystem::path& p, const std::filesystem::path& dir);

// BadInput naming the symlink's target when `dst`'s folder resolves outside `out` or inside `root`
// (both canonical); `dst` itself is not followed (files are renamed over it, which replaces a link).
Status check_export_target(const std::filesystem::path& dst, const std::filesystem::path& out,
                           const std::filesystem::path& root);

}  // namespace flarerig
