// The shared catalogue side by side with SQLite on one synthetic rig catalogue: insert rate, the filtered
// pair queries' p50 / p95 on both engines, and `catalog sync` throughput into a real PostgreSQL server.
#pragma once

namespace flarerig::bench {

void shared_catalog_bench(int flare_rows);

}  // namespace flarerig::bench
