// Catalogue at scale: a synthetic million-capture catalogue, filtered pair query latency, insert rate
// against a bare sqlite3 loop, verify throughput against raw SHA-256.
#pragma once

namespace flarerig::bench {

void catalog_bench(int flare_rows);

}  // namespace flarerig::bench
