// Where a rig's catalogue lives: catalog.sqlite in its dataset root (the default: a rig in a field at night
// has no network), or the lab's PostgreSQL server (`--catalog postgresql://...`), where the rig's rows are
// the shared catalogue's rows keyed by its rig uid. The files stay under the root either way.
#pragma once
#include <filesystem>
#include <string>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct CatalogLocation {
  std::filesystem::path root;  // the dataset root: the files, and catalog.sqlite when url is empty
  std::string url;             // postgresql://...: the catalogue is there instead

  bool on_postgres() const { return !url.empty(); }
  std::string describe() const;  // "ROOT/catalog.sqlite" or "ROOT on URL (password hidden)"
};

// The catalogue of the rig at root: on the server named by $FLARERIG_CATALOG when it is set (a lab whose
// rigs keep their catalogues on PostgreSQL sets it once, as flarerigd's --catalog reads it too), else
// root/catalog.sqlite. Every command that takes --root opens its catalogue through this.
CatalogLocation rig_catalog_at(const std::filesystem::path& root);

// Opens the rig's catalogue, creating and migrating it if needed. On PostgreSQL the rig is found by
// (host, root) in the shared catalogue's rig_root, and registered there on its first open.
Result<Catalog> open_catalog(const CatalogLocation& where);
// Never creates or migrates; every write is refused.
Result<Catalog> open_catalog_read_only(const CatalogLocation& where);

}  // namespace flarerig
