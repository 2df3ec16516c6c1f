// PostgreSQL's own SQL on a libpq Connection (pg_connection.h), for the shared (lab) catalogue's code, which
// is written for PostgreSQL and not translated from SQLite's dialect: parameters $N go as text with no type
// (the server infers each from where it goes; `$1::uuid` says so), the whole result is read as text.
// Without parameters the text may hold several statements (a migration).
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "daemon/catalog/pg/pg_connection.h"

namespace flarerig::pg {

struct NativeResult {
  std::vector<std::string> columns;
  std::vector<unsigned> types;  // the columns' type OIDs
  std::vector<std::vector<std::optional<std::string>>> rows;
  std::int64_t affected = 0;  // rows an INSERT / UPDATE / DELETE touched

  bool empty() const { return rows.empty(); }
  std::string text(size_t row, size_t col) const { return rows[row][col].value_or(""); }
  std::int64_t integer(size_t row, size_t col) const;
  bool boolean(size_t row, size_t col) const { return rows[row][col] && (*rows[row][col])[0] == 't'; }
};

using NativeParams = std::vector<std::optional<std::string>>;

std::string float_text(double v);  // %.17g: the double back exactly

// The text of a parameter value (NULL for an empty optional).
template <typename T>
std::optional<std::string> param(const T& v) {
  if constexpr (std::is_same_v<T, std::string> || std::is_same_v<T, std::string_view>)
    return std::string(v);
  else if constexpr (std::is_convertible_v<T, const char*>)
    return std::string(v);
  else if constexpr (std::is_floating_point_v<T>)
    return float_text(v);
  else
    return std::to_string(v);
}
template <typename T>
std::optional<std::string> param(const std::optional<T>& v) {
  return v ? param(*v) : std::nullopt;
}
// Runs `sql` (reconnecting first if the connection was lost, as every statement does).
Result<NativeResult> run_native(Connection& c, std::string_view sql, const NativeParams& params = {});

}  // namespace flarerig::pg
