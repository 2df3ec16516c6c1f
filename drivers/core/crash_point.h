// Test seam for crash safety: FLARERIG_CRASH_AT=<point>:<n> kills the process with SIGKILL the n-th time
// it passes <point> (e.g. "shot-linked:3" = after the 3rd file is renamed into place, before its row
// commits). Points: shot-downloaded, shot-linked, shot-hashed, shot-in-transaction, shot-committed.
// Unset (always, outside tests) it costs one branch.
#pragma once

namespace flarerig {

void crash_point(const char* name);

}  // namespace flarerig
