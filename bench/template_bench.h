// Scattering templates from a catalogue against the sim's true flare layer (--only templates).
#pragma once

namespace flarerig::bench {

void template_bench(int seeds);

}  // namespace flarerig::bench
