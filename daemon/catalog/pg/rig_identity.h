// This dataset root's rig identity (schema/*_rig_identity.sql): the UUID every synced row is keyed by.
#pragma once
#include <string>

#include "daemon/catalog/catalog.h"

namespace flarerig::shared {

Result<std::string> rig_uid(Catalog& catalog);

}  // namespace flarerig::shared
