// Reading the small CSV files people hand to flarerig (positions, plate points): RFC 4180 records as
// Python's csv module, spreadsheets and hand editors write them — LF or CRLF, a UTF-8 BOM, quoted fields.
#pragma once
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig {

struct CsvRecord {
  int line = 0;                     // 1-based line where the record starts, for error messages
  std::vector<std::string> fields;  // unquoted, "" turned back into "
};

struct CsvReadOptions {
  bool skip_comments = true;  // a record whose first character is an unquoted '#' is skipped
};

// Records of `text`; blank lines (anywhere, trailing included) are skipped. `source` names the input in
// errors ("positions.csv line 7: ..."): an unterminated quote or text after a closing quote is BadInput.
Result<std::vector<CsvRecord>> parse_csv(std::string_view text, std::string_view source, CsvReadOptions options = {});

// parse_csv on a file's bytes; NotFound if it cannot be read.
Result<std::vector<CsvRecord>> read_csv_file(const std::filesystem::path& path, CsvReadOptions options = {});

// The field as a finite number (surrounding spaces allowed, nothing else): BadInput naming the source,
// line and `what` otherwise.
Result<double> csv_number(const CsvRecord& record, size_t column, std::string_view source, std::string_view what);

}  // namespace flarerig
