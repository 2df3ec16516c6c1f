// Rendered sim pairs kept on disk between bench runs (a 24 MP pair takes minutes to render on a loaded machine).
#pragma once
#include <filesystem>

#include "mocks/sim/sim_pair.h"

namespace flarerig::bench {

// The directory pairs are kept in (empty: render every time). Set from flarerig_bench --pair-cache.
std::filesystem::path& pair_cache_dir();

// render_pair(spec), from the cache when this spec was rendered before (float TIFF, exact), else rendered
// and stored. The cache key holds every field of the spec the bench varies.
sim::SimPair cached_pair(const sim::SimPairSpec& spec);

}  // namespace flarerig::bench
