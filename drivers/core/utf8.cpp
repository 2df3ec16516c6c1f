#include "drivers/core/utf8.h"

#include <algorithm>

#include <unicode/unistr.h>
#include <unicode/utf8.h>

namespace flarerig {

bool is_valid_utf8(std::string_view s) {
  const auto* p = reinterpret_cast<const uint8_t*>(s.data());
  const auto n = static_cast<int32_t>(s.size());
  for (int32_t i = 0; i < n;) {
    UChar32 c;
    U8_NEXT(p, i, n, c);
    if (c < 0) return false;
  }
  return true;
}

std::string sanitize_utf8(std::string_view s) {
  const bool has_nul = s.find('\0') != std::string_view::npos;
  if (!has_nul && is_valid_utf8(s)) return std::string(s);
  std::string kept(s);
  kept.erase(std::remove(kept.begin(), kept.end(), '\0'), kept.end());
  std::string out;
  icu::UnicodeString::fromUTF8(icu::StringPiece(kept.data(), static_cast<int32_t>(kept.size())))
      .toUTF8String(out);  // ill-formed -> U+FFFD
  return out;
}

}  // namespace flarerig
