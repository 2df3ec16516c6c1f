// PostgreSQL's own SQL: PQexec / PQexecParams, untyped text parameters, the result copied out as text.
#include "daemon/catalog/pg/pg_native_query.h"

#include <cstdio>
#include <cstdlib>

#include <libpq-fe.h>

namespace flarerig::pg {

std::int64_t NativeResult::integer(size_t row, size_t col) const {
  const auto& v = rows[row][col];
  return v ? std::strtoll(v->c_str(), nullptr, 10) : 0;
}

std::string float_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

Result<NativeResult> run_native(Connection& c, std::string_view sql, const NativeParams& params) {
  if (auto s = c.ready(); !s) return std::unexpected(s.error());
  const std::string text(sql);
  PGresult* r = nullptr;
  if (params.empty()) {
    r = c.run(text.c_str());
  } else {
    std::vector<const char*> values;
    for (const auto& p : params) values.push_back(p ? p->c_str() : nullptr);
    r = PQexecParams(c.conn_, text.c_str(), static_cast<int>(values.size()), nullptr, values.data(), nullptr, nullptr,
                     0);
  }
  const ExecStatusType st = PQresultStatus(r);
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
    Error e = result_error(r, c.message());
    if (e.code == ErrorCode::Disconnected) c.lost_ = true;
    PQclear(r);
    return std::unexpected(e);
  }
  NativeResult out;
  const int ncol = PQnfields(r), nrow = PQntuples(r);
  for (int col = 0; col < ncol; ++col) {
    out.columns.emplace_back(PQfname(r, col));
    out.types.push_back(PQftype(r, col));
  }
  out.rows.resize(static_cast<size_t>(nrow));
  for (int row = 0; row < nrow; ++row)
    for (int col = 0; col < ncol; ++col)
      out.rows[row].push_back(PQgetisnull(r, row, col)
                                  ? std::nullopt
                                  : std::optional<std::string>(std::string(
                                        PQgetvalue(r, row, col), static_cast<size_t>(PQgetlength(r, row, col)))));
  const char* affected = PQcmdTuples(r);
  out.affected = affected && *affected ? std::strtoll(affected, nullptr, 10) : 0;
  PQclear(r);
  return out;
}

}  // namespace flarerig::pg
