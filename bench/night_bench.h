// The static check at night: light-level sweep on the sim and the independent generator (--only night).
#pragma once

namespace flarerig::bench {

void night_bench(int seeds);

}  // namespace flarerig::bench
