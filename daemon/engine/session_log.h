// Catalogue bookkeeping both engines (capture sessions, calibration runs) share when a session ends
// early or a device fails: the rows and events, in the order and transaction crash recovery relies on.
#pragma once
#include <functional>
#include <string>

#include "daemon/catalog/catalog.h"

namespace flarerig {

// One transaction: the session ends 'aborted' with the reason, the engine saves its state
// (`save_state`), the event is logged. Nothing is written unless all three are.
Status commit_abort(Catalog& catalog, RowId session_id, const std::string& reason, const std::function<Status()>& save_state);

// A device fault: the engine's (already suspended) state is saved and the fault logged. Best effort —
// the fault may be the catalogue's own, and the engine stays suspended either way.
void record_suspend(Catalog& catalog, RowId session_id, const Error& fault, const std::function<Status()>& save_state);

}  // namespace flarerig
