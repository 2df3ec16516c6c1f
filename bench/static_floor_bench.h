// Where the lens-change error floor of the static check comes from (flarerig_bench --only floor).
#pragma once

namespace flarerig::bench {

void static_floor_bench();

}  // namespace flarerig::bench
