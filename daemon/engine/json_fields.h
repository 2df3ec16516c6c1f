// Reading plans from JSON: a typed field (absent is fine, wrong type is an error naming it) and the
// exposure settings block both plan kinds carry.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

template <typename T>
Status read_field(const nlohmann::json& j, const char* key, T& out, const char* what = "plan") {
  if (!j.contains(key)) return {};
  try {
    out = j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    return fail(ErrorCode::BadInput, std::string(what) + " field '" + key + "' has the wrong type");
  }
  return {};
}

Result<ExposureSettings> settings_from_json(const nlohmann::json& j);
nlohmann::json settings_to_json(const ExposureSettings& s);

}  // namespace flarerig
