// Test seam for crash safety: FLARERIG_CRASH_AT=<point>:<n> kills the process with SIGKILL the n-th time
// it passes <point> (e.g. "shot-linked:3" = after the 3rd file is renamed into place, before its row
// commits). kCrashPoints lists every point the code defines (`flarerigd --crash-points` prints them);
// the crash tests enumerate it. Unset (always, outside tests) it costs one branch.
#pragma once
#include <array>

namespace flarerig {

inline constexpr std::array<const char*, 7> kCrashPoints = {
    "shot-downloaded",      // the camera's file is in its temporary name
    "shot-linked",          // renamed into place and the directory fsynced, no row yet
    "shot-hashed",          // SHA-256 computed
    "shot-in-transaction",  // a shot step's rows + cursor written, not committed
    "shot-committed",       // a shot step committed, memory not yet updated
    "step-in-transaction",  // any other step (start, confirm, pause, resume, abort, analysis) written, not committed
    "step-committed",       // that step committed, memory not yet updated
};

void crash_point(const char* name);
// In-process tests (after fork): arm `name` for its n-th pass, whatever FLARERIG_CRASH_AT says.
void arm_crash_point(const char* name, int n);

}  // namespace flarerig
