// The static check on a reduced decode: error and time per decode option (flarerig_bench --only decode).
#pragma once

namespace flarerig::bench {

void static_decode_bench(int pairs);

}  // namespace flarerig::bench
