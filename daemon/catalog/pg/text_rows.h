// Every row of a query as text: how the PostgreSQL setup code (rig_catalog.cpp, rig_reader.cpp) reads the
// server's answers about roles, schemas and rigs.
#pragma once
#include <string>
#include <string_view>
#include <vector>

#include "daemon/catalog/database.h"

namespace flarerig::pg {

using TextRows = std::vector<std::vector<std::string>>;

// `sql` with `args` bound to ?1, ?2, ... in order.
template <typename... Args>
Result<TextRows> rows_of(Database& db, std::string_view sql, const Args&... args) {
  auto st = db.prepare(sql);
  if (!st) return std::unexpected(st.error());
  int i = 0;
  (st->bind(++i, args), ...);
  TextRows out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return out;
    std::vector<std::string> r;
    for (int c = 0; c < st->column_count(); ++c) r.push_back(st->column_text(c));
    out.push_back(std::move(r));
  }
}

}  // namespace flarerig::pg
