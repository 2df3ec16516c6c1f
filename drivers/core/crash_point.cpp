#include "drivers/core/crash_point.h"

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <string>

namespace flarerig {
namespace {

struct Armed {
  std::string name;
  int n = 0, count = 0;
};

Armed& armed() {
  static Armed a = [] {
    Armed out;
    if (const char* spec = std::getenv("FLARERIG_CRASH_AT")) {
      const char* colon = std::strrchr(spec, ':');
      out.name = colon ? std::string(spec, static_cast<size_t>(colon - spec)) : std::string(spec);
      out.n = colon ? std::atoi(colon + 1) : 1;
    }
    return out;
  }();
  return a;
}

}  // namespace

void crash_point(const char* name) {
  Armed& a = armed();
  if (a.n <= 0 || a.name != name) return;
  if (++a.count == a.n) std::raise(SIGKILL);
}

void arm_crash_point(const char* name, int n) {
  Armed& a = armed();
  a.name = name;
  a.n = n;
  a.count = 0;
}

}  // namespace flarerig
