#include "daemon/catalog/pg/rig_identity.h"

#include <unistd.h>

namespace flarerig::shared {

Result<std::string> rig_uid(Catalog& catalog) {
  auto st = catalog.db().prepare("SELECT uid FROM rig_identity WHERE id = 1");
  if (!st) return std::unexpected(st.error());
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return fail(ErrorCode::Internal, catalog.root().string() + ": the catalogue has no rig identity row");
  return st->column_text(0);
}

std::string this_host() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "";
  return buf;
}

}  // namespace flarerig::shared
