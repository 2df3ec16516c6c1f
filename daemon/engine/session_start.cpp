#include "daemon/engine/session_start.h"

#include "daemon/engine/kind_registry.h"

namespace flarerig {

Status restore_open_session(EngineCore& core, Catalog& catalog, Rig& rig) {
  KindContext ctx{core, catalog, rig};
  return restore_open_session(ctx);
}

}  // namespace flarerig
