#include "drivers/core/crash_point.h"

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <string>

namespace flarerig {

void crash_point(const char* name) {
  static const char* spec = std::getenv("FLARERIG_CRASH_AT");
  if (!spec) return;
  static int count = 0;
  const char* colon = std::strrchr(spec, ':');
  const size_t len = colon ? static_cast<size_t>(colon - spec) : std::strlen(spec);
  if (std::strlen(name) != len || std::strncmp(spec, name, len) != 0) return;
  const int n = colon ? std::atoi(colon + 1) : 1;
  if (++count == n) std::raise(SIGKILL);
}

}  // namespace flarerig
