// Strings from devices (a camera's model, serial, property values) are whatever bytes the firmware sends.
// The JSON writers (nlohmann::json::dump) throw on invalid UTF-8, so the drivers hand on only valid UTF-8:
// every ill-formed sequence becomes U+FFFD (ICU's UTF-8 conversion), NUL bytes are dropped.
#pragma once
#include <string>
#include <string_view>

namespace flarerig {

// Valid UTF-8: `s` itself when it already is (and has no NUL), else with U+FFFD for each ill-formed sequence.
std::string sanitize_utf8(std::string_view s);
bool is_valid_utf8(std::string_view s);

}  // namespace flarerig
