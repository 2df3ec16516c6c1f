// SQLite -> PostgreSQL, for the constant SQL the catalogue code writes (see pg_dialect.h for the list).
#include "daemon/catalog/pg/pg_dialect.h"

#include <algorithm>
#include <cctype>
#include <regex>

namespace flarerig::pg {
namespace {

// Placeholders to $N; literals, quoted names and comments copied as they are.
std::string renumber_placeholders(std::string_view in, int& highest) {
  std::string out;
  out.reserve(in.size() + 16);
  highest = 0;
  for (size_t i = 0; i < in.size();) {
    const char c = in[i];
    if (c == '\'' || c == '"') {  // '...' with '' inside, "..." with "" inside
      size_t j = i + 1;
      while (j < in.size()) {
        if (in[j] == c) {
          if (j + 1 < in.size() && in[j + 1] == c) {
            j += 2;
            continue;
          }
          break;
        }
        ++j;
      }
      out.append(in.substr(i, j + 1 - i));
      i = j + 1;
    } else if (c == '/' && i + 1 < in.size() && in[i + 1] == '*') {  // /* ... */, copied whole
      const size_t j = in.find("*/", i + 2);
      const size_t end = j == std::string_view::npos ? in.size() : j + 2;
      out.append(in.substr(i, end - i));
      i = end;
    } else if (c == '-' && i + 1 < in.size() && in[i + 1] == '-') {
      const size_t j = in.find('\n', i);
      const size_t end = j == std::string_view::npos ? in.size() : j;
      out.append(in.substr(i, end - i));
      i = end;
    } else if (c == '?') {
      size_t j = i + 1;
      while (j < in.size() && std::isdigit(static_cast<unsigned char>(in[j]))) ++j;
      const int n = j > i + 1 ? std::stoi(std::string(in.substr(i + 1, j - i - 1))) : highest + 1;
      highest = std::max(highest, n);
      out += '$';
      out += std::to_string(n);
      i = j;
    } else {
      out += c;
      ++i;
    }
  }
  return out;
}

// group_concat(x, sep) -> string_agg((x)::text, sep); group_concat(x) -> string_agg((x)::text, ',').
std::string rewrite_group_concat(std::string s) {
  static const std::regex head(R"(\bgroup_concat\s*\()", std::regex::icase);
  std::smatch m;
  std::string out;
  while (std::regex_search(s, m, head)) {
    const size_t open = static_cast<size_t>(m.position(0) + m.length(0));
    int depth = 1;
    size_t comma = std::string::npos, close = open;
    for (; close < s.size() && depth > 0; ++close) {
      if (s[close] == '(')
        ++depth;
      else if (s[close] == ')')
        --depth;
      else if (s[close] == ',' && depth == 1 && comma == std::string::npos)
        comma = close;
    }
    if (depth != 0) break;         // unbalanced: leave it to the server's error
    const size_t end = close - 1;  // the closing ')'
    const std::string arg = s.substr(open, (comma == std::string::npos ? end : comma) - open);
    const std::string sep = comma == std::string::npos ? "','" : s.substr(comma + 1, end - comma - 1);
    out += s.substr(0, static_cast<size_t>(m.position(0)));
    out += "string_agg((" + arg + ")::text," + sep + ")";
    s = s.substr(end + 1);
  }
  return out + s;
}

}  // namespace

TranslatedSql to_postgres(std::string_view sqlite_sql, const std::set<std::string, std::less<>>& id_tables) {
  TranslatedSql t;
  std::string s = renumber_placeholders(sqlite_sql, t.parameters);
  // Trailing ';' and space: clauses get appended.
  while (!s.empty() && (std::isspace(static_cast<unsigned char>(s.back())) || s.back() == ';')) s.pop_back();

  static const std::regex begin_immediate(R"(^\s*BEGIN\s+IMMEDIATE\s*$)", std::regex::icase);
  if (std::regex_match(s, begin_immediate)) {
    t.text = "BEGIN";
    t.begin_immediate = true;
    return t;
  }
  static const std::regex plain(R"(^\s*(BEGIN|COMMIT|ROLLBACK)(\s+TRANSACTION)?\s*$)", std::regex::icase);
  if (std::smatch m; std::regex_match(s, m, plain)) {
    t.text = m[1].str();
    std::transform(t.text.begin(), t.text.end(), t.text.begin(),
                   [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
    return t;
  }

  static const std::regex insert_head(R"(^(\s*INSERT\s+)(OR\s+IGNORE\s+)?(INTO\s+)([A-Za-z_][A-Za-z0-9_]*))",
                                      std::regex::icase);
  std::smatch m;
  if (std::regex_search(s, m, insert_head)) {
    const bool ignore = m[2].matched;
    const std::string table = m[4].str();
    std::string rest = s.substr(static_cast<size_t>(m.length(0)));
    // ON CONFLICT (cols): a rig's view is keyed by (rig_uid, cols) underneath, so the arbiter names rig_uid too.
    static const std::regex conflict(R"(\bON\s+CONFLICT\s*\()", std::regex::icase);
    rest = std::regex_replace(rest, conflict, "ON CONFLICT (rig_uid, ");
    s = m[1].str() + m[3].str() + table + rest;
    // Clauses go after the statement's text; on a line of their own if its last line ends in a comment.
    const size_t last_line = s.rfind('\n');
    const char* sep = s.find("--", last_line == std::string::npos ? 0 : last_line) != std::string::npos ? "\n" : " ";
    if (ignore) s += std::string(sep) + "ON CONFLICT DO NOTHING";
    static const std::regex returning(R"(\bRETURNING\b)", std::regex::icase);
    if (id_tables.contains(table) && !std::regex_search(s, returning)) {
      s += std::string(sep) + "RETURNING id";
      t.returns_id = true;
    }
  }
  // SQLite's unary + before a column keeps its planner off that column's index; PostgreSQL has no unary +
  // for text, and plans on its own.
  static const std::regex unary_plus(R"(\b(AND|OR|WHERE|ON|NOT)(\s+)\+(?=[A-Za-z_]))", std::regex::icase);
  s = std::regex_replace(s, unary_plus, "$1$2");
  t.text = rewrite_group_concat(std::move(s));
  return t;
}

}  // namespace flarerig::pg
