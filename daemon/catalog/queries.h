// Read queries over the catalogue for the dataset's users: sessions, scenes, captures, pairs with
// filters, one record in full, and read-only SQL with a time limit. Filters are bound parameters on
// constant SQL; sort keys come from a fixed list.
#pragma once
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<SqlValue>> rows;
};
nlohmann::json table_to_json(const Table& t);  // array of objects
std::string table_to_csv(const Table& t);      // RFC 4180, header line first
std::string table_to_text(const Table& t);     // aligned columns for a terminal
// Only `columns`, in that order; BadInput listing the table's columns when one of them is not there.
Result<Table> select_columns(const Table& t, const std::vector<std::string>& columns);

struct PairFilter {
  std::optional<std::string> degradation;            // oil | dust | fingerprint | scratch | other
  std::optional<RowId> session, scene;               // scene = scene row id
  std::optional<std::string> operator_name, camera;  // camera: model or serial
  std::optional<std::string> since, until;           // ISO 8601 date or time, on the flare capture
  std::string verdict = "accepted";                  // accepted | rejected | all
  std::optional<double> min_shift_px, max_shift_px, min_confidence;
  std::optional<int> min_light_sources, max_light_sources;  // of the GT
  std::string sort = "id";                                  // id | shift | confidence | captured_at | light_sources
  bool descending = false;
  int limit = 0;  // 0: all
};

Result<Table> query_pairs(Catalog& catalog, const PairFilter& filter);
// Capture sessions (a calibration run's session row is not one: see calibration_store.h).
Result<Table> query_sessions(Catalog& catalog);
Result<Table> query_scenes(Catalog& catalog, std::optional<RowId> session);
Result<Table> query_captures(Catalog& catalog, std::optional<std::string> kind, std::optional<RowId> session,
                             int limit);
// Everything known about one capture (with its light sources and pairs) or one pair (with both captures).
Result<nlohmann::json> show_capture(Catalog& catalog, RowId id);
Result<nlohmann::json> show_pair(Catalog& catalog, RowId id);
// For power users (`catalog sql`); the catalogue must be opened read-only. Exactly one statement, and an
// authorizer lets it only read (SELECT / WITH / VALUES over the catalogue's tables and SQL functions):
// ATTACH, PRAGMA, VACUUM [INTO], transactions and writes are refused before anything runs (BadInput).
// The time limit covers the whole run, the rows handed to `on_row` (their output) included (Timeout);
// `max_bytes` caps any one value (SQLite's length limit: zeroblob(1e9) fails at once) and the sum of
// every value handed on (BadInput naming --max-mb). BLOBs come as text X'hex' (an SQL literal).
// (SqlLimits: database.h; each engine implements this as Database::stream_read_only.)
Status stream_sql(Catalog& catalog, const std::string& sql, const SqlLimits& limits,
                  const std::function<void(const std::vector<std::string>& columns)>& on_columns,
                  const std::function<void(const std::vector<SqlValue>& row)>& on_row);
// stream_sql collected into a Table.
Result<Table> run_sql(Catalog& catalog, const std::string& sql, const SqlLimits& limits);
Result<Table> run_sql(Catalog& catalog, const std::string& sql, std::chrono::milliseconds limit);

}  // namespace flarerig
