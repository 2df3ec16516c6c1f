// flarerig synth at 512²: pairs/s per variant against the I/O floor of the same run (decode the inputs,
// encode and write the outputs), and peak memory with a 10,000-template folder.
#pragma once

namespace flarerig::bench {

void synth_bench(bool quick);

}  // namespace flarerig::bench
