// Ghost analysis (issue #15): detection figures on decentred sim frames and the time per 24 MP view.
#pragma once

namespace flarerig::bench {

// `frames` sim frames per condition (1 MP whole frames, 1 MP pair flare layers), then one 24 MP frame.
void ghost_bench(int frames, bool with_24mp);

}  // namespace flarerig::bench
