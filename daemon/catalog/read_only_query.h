// Messages and limits shared by the engines' read-only queries (`catalog sql`: queries.h stream_sql).
#pragma once
#include <cstdint>
#include <string>

#include <fmt/format.h>

namespace flarerig {

inline std::string size_text(std::int64_t bytes) {
  constexpr std::int64_t kMb = 1024 * 1024;
  return bytes % kMb == 0 ? fmt::format("{} MB", bytes / kMb) : fmt::format("{} bytes", bytes);
}

inline constexpr const char* kReadOnlyHint =
    "`catalog sql` runs one read-only query (SELECT / WITH / VALUES) on the catalogue, which it opens read-only";

inline std::string result_too_large(std::int64_t max_bytes) {
  return fmt::format(
      "the result is larger than {} (--max-mb): narrow the query (WHERE, LIMIT) "
      "or raise the cap; the rows before it were printed",
      size_text(max_bytes));
}

}  // namespace flarerig
