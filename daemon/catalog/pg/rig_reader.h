// `catalog sql` on the lab's PostgreSQL: a role per rig that can only read that rig (docs/lab.md, "Roles").
//
// flarerig_read_<uid> (LOGIN, no other attribute, CONNECTION LIMIT 4) has USAGE on the rig's schema
// rig_<uid> and SELECT on its views, nothing on the shared tables underneath (the views read them with
// their owner's rights, limited to the rig), nothing on other rigs' schemas; its settings are
// default_transaction_read_only = on, statement_timeout = 5 s, idle_in_transaction_session_timeout,
// work_mem, temp_file_limit and search_path = rig_<uid>. Being a role of its own, it can signal no rig's
// backend (pg_terminate_backend on another role is refused). PostgreSQL lets any role write large objects
// (lo_from_bytea) and NOTIFY even in a read-only transaction, so those functions are revoked from PUBLIC.
// `flarerig catalog server init --root R` (the lab admin, once per rig, with FLARERIG_CATALOG naming a
// superuser) makes it with a fresh random password and writes its URL to R/.flarerig-sql.url
// (0600); `catalog sql` reads that file (or $FLARERIG_CATALOG_READER) and refuses to run as a superuser
// or as the owner of the shared tables.
#pragma once
#include <filesystem>
#include <string>

#include "daemon/catalog/catalog.h"
#include "daemon/catalog/catalog_location.h"

namespace flarerig {

inline constexpr const char* kReaderUrlFile = ".flarerig-sql.url";

struct RigReader {
  std::string role;
  std::string url;  // the admin's URL with the reader's user and password
  std::filesystem::path url_file;
};

// Creates (or refreshes, with a new password) the rig's read-only role and writes its URL file.
Result<RigReader> init_rig_reader(const CatalogLocation& where);
// The reader's URL for a rig: $FLARERIG_CATALOG_READER, else ROOT/.flarerig-sql.url; BadInput naming
// `catalog server init` when neither is there.
Result<std::string> rig_reader_url(const std::filesystem::path& root);
// The rig's catalogue for `catalog sql`, connected as its reader. BadInput when the URL's role is a
// superuser, owns the shared tables, or may write.
Result<Catalog> open_catalog_as_reader(const std::filesystem::path& root, const std::string& reader_url);
// The name of a rig's reader role, from its schema name rig_<uid>.
std::string reader_role_of(const std::string& rig_schema);

}  // namespace flarerig
