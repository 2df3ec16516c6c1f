// The cause of a rejection without its numbers, so that summaries count by cause: "camera moved 2.913 +-
// 0.012 px (limit 0.25)" and "camera moved 2.916 +- 0.011 px (limit 0.25)" are both "camera moved".
#pragma once
#include <cctype>
#include <sstream>
#include <string>

namespace flarerig {

// Each "; "-separated clause loses its parenthesised parts, every word holding a digit and the units and
// signs around numbers (+-, px, deg, %); what is left of the clauses is joined with "; ".
inline std::string rejection_cause(const std::string& reason) {
  std::string out;
  std::size_t start = 0;
  while (start <= reason.size()) {
    std::size_t end = reason.find(';', start);
    if (end == std::string::npos) end = reason.size();
    std::string clause, kept;
    int depth = 0;
    for (std::size_t i = start; i < end; ++i) {
      const char ch = reason[i];
      if (ch == '(')
        ++depth;
      else if (ch == ')' && depth > 0)
        --depth;
      else if (depth == 0)
        clause += ch;
    }
    std::istringstream words(clause);
    for (std::string w; words >> w;) {
      bool digit = false;
      for (const char ch : w) digit = digit || std::isdigit(static_cast<unsigned char>(ch));
      if (digit || w == "+-" || w == "±" || w == "px" || w == "deg" || w == "%") continue;
      kept += (kept.empty() ? "" : " ") + w;
    }
    while (!kept.empty() && (kept.back() == ':' || kept.back() == ',')) kept.pop_back();
    if (!kept.empty()) out += (out.empty() ? "" : "; ") + kept;
    start = end + 1;
  }
  return out.empty() ? "(no reason recorded)" : out;
}

}  // namespace flarerig
