// This dataset root's rig identity (schema/*_rig_identity.sql): the UUID every synced row is keyed by.
#pragma once
#include <string>

#include "daemon/catalog/catalog.h"

namespace flarerig::shared {

Result<std::string> rig_uid(Catalog& catalog);

// This machine's host name, as the shared catalogue records it beside each rig's root.
std::string this_host();

}  // namespace flarerig::shared
