// `flarerig synth merge OUT`: the shards of a sharded run (`--shard i/N`, each writing
// manifest-shard-i-of-N.json into the same OUT) checked and joined into the manifest.json an unsharded run
// writes — every shard present, made with the same options, complete (each of its items has its meta and
// its four images); refused with what to re-run otherwise.
#pragma once
#include <filesystem>

#include "drivers/core/error.h"

namespace flarerig::synth {

struct MergeReport {
  int shards = 0, items = 0, skipped = 0;
  std::filesystem::path manifest;
};

// Errors: NotFound (no shard manifest in OUT), BadInput (a shard missing, made with other options, or
// incomplete; names the shard to re-run).
Result<MergeReport> merge_shards(const std::filesystem::path& out);

}  // namespace flarerig::synth
