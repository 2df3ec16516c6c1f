// libFuzzer target: fuzz::psfp_reply (fuzz/harnesses.h). Built and run by `./run.sh fuzz`.
#include "fuzz/harnesses.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (!flarerig::fuzz::psfp_reply(data, size)) __builtin_trap();
  return 0;
}
