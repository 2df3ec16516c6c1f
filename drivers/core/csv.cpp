// RFC 4180 record splitter: quotes, "" escapes, separators and line breaks inside quotes, LF/CRLF/CR.
#include "drivers/core/csv.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

namespace flarerig {
namespace {

bool is_blank(const CsvRecord& r) { return r.fields.size() == 1 && r.fields[0].empty(); }

}  // namespace

Result<std::vector<CsvRecord>> parse_csv(std::string_view text, std::string_view source, CsvReadOptions options) {
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  std::vector<CsvRecord> out;
  CsvRecord record{1, {""}};
  int line = 1;
  bool comment = false;  // inside a '#' record: skip to the end of the line
  size_t i = 0;
  auto end_record = [&] {
    if (!comment && !is_blank(record)) out.push_back(std::move(record));
    comment = false;
    record = CsvRecord{line, {""}};
  };
  while (i < text.size()) {
    const char c = text[i];
    if (c == '\r' || c == '\n') {
      i += (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ? 2 : 1;
      ++line;
      end_record();
      continue;
    }
    if (comment) {
      ++i;
      continue;
    }
    std::string& field = record.fields.back();
    if (c == ',') {
      record.fields.emplace_back();
      ++i;
    } else if (c == '"' && field.empty()) {
      const int opened = line;
      ++i;
      for (;;) {
        if (i >= text.size())
          return fail(ErrorCode::BadInput,
                      fmt::format("{} line {}: a quoted field opened here is never closed", source, opened));
        if (text[i] == '"') {
          if (i + 1 < text.size() && text[i + 1] == '"') {
            field += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        if (text[i] == '\n' || (text[i] == '\r' && (i + 1 >= text.size() || text[i + 1] != '\n'))) ++line;
        field += text[i++];
      }
      if (i < text.size() && text[i] != ',' && text[i] != '\r' && text[i] != '\n')
        return fail(ErrorCode::BadInput,
                    fmt::format("{} line {}: text after a closing quote (write a quote inside a quoted field as \"\")",
                                source, line));
    } else if (c == '"') {
      return fail(
          ErrorCode::BadInput,
          fmt::format("{} line {}: a quote inside an unquoted field (quote the whole field and double the quote)",
                      source, line));
    } else {
      if (c == '#' && options.skip_comments && record.fields.size() == 1 && field.empty()) {
        comment = true;
        ++i;
        continue;
      }
      field += c;
      ++i;
    }
  }
  end_record();
  return out;
}

Result<std::vector<CsvRecord>> read_csv_file(const std::filesystem::path& path, CsvReadOptions options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorCode::NotFound, "cannot read " + path.string());
  std::stringstream bytes;
  bytes << in.rdbuf();
  return parse_csv(bytes.str(), path.string(), options);
}

Result<double> csv_number(const CsvRecord& record, size_t column, std::string_view source, std::string_view what) {
  if (column >= record.fields.size())
    return fail(ErrorCode::BadInput, fmt::format("{} line {}: no {} (want at least {} columns, got {})", source,
                                                 record.line, what, column + 1, record.fields.size()));
  const std::string& s = record.fields[column];
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  while (end && (*end == ' ' || *end == '\t')) ++end;
  if (s.empty() || end == s.c_str() || *end != '\0' || !std::isfinite(v))
    return fail(ErrorCode::BadInput,
                fmt::format("{} line {}: {} must be a number, got '{}'", source, record.line, what, s));
  return v;
}

}  // namespace flarerig
