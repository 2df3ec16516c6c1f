// Reading plans from JSON: a typed field (absent is fine, wrong type is an error naming it) and the
// exposure settings block both plan kinds carry.
#pragma once
#include <initializer_list>
#include <string>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

// Absent: `out` keeps its default. Present: exactly the type — 1.5 is no count, "1" no number, 1 no bool.
template <typename T>
Status read_field(const nlohmann::json& j, const char* key, T& out, const char* what = "plan") {
  if (!j.contains(key)) return {};
  const auto& v = j.at(key);
  bool ok = true;
  if constexpr (std::is_same_v<T, bool>)
    ok = v.is_boolean();
  else if constexpr (std::is_integral_v<T>)
    ok = v.is_number_integer();
  else if constexpr (std::is_floating_point_v<T>)
    ok = v.is_number();
  else if constexpr (std::is_same_v<T, std::string>)
    ok = v.is_string();
  if (!ok) return fail(ErrorCode::BadInput, std::string(what) + " field '" + key + "' has the wrong type: " + v.dump());
  try {
    out = v.get<T>();
  } catch (const nlohmann::json::exception&) {
    return fail(ErrorCode::BadInput, std::string(what) + " field '" + key + "' has the wrong type");
  }
  return {};
}

// A key the reader does not know is a typo the user should hear about, not a silent default.
inline Status only_known_keys(const nlohmann::json& j, std::initializer_list<const char*> known,
                              const char* what = "plan") {
  for (const auto& [key, _] : j.items()) {
    bool found = false;
    for (const char* k : known) found = found || key == k;
    if (!found) {
      std::string list;
      for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      return fail(ErrorCode::BadInput, std::string(what) + " has no field '" + key + "' (fields: " + list + ")");
    }
  }
  return {};
}

// Free text stored in the catalogue: no NUL or other control characters (a NUL cuts one column and not
// another).
inline Status plain_text(const std::string& s, const char* field, const char* what = "plan") {
  for (unsigned char ch : s)
    if (ch < 0x20 && ch != '\t')
      return fail(ErrorCode::BadInput, std::string(what) + " field '" + field + "' holds a control character");
  return {};
}

Result<ExposureSettings> settings_from_json(const nlohmann::json& j);
nlohmann::json settings_to_json(const ExposureSettings& s);

}  // namespace flarerig
