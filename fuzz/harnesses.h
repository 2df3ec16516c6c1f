// The fuzz harnesses, shared by the libFuzzer targets (fuzz/*_fuzz.cpp, built by `./run.sh fuzz`) and the
// unit test that replays tests/fuzz-regressions/ in the normal build. Each returns false when an invariant
// is broken (the fuzz targets trap on it); a crash or an exception is a finding by itself.
#pragma once
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "daemon/engine/plan.h"
#include "drivers/core/csv.h"
#include "drivers/core/image_limits.h"
#include "drivers/core/utf8.h"

namespace flarerig::fuzz {

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) { return {reinterpret_cast<const char*>(data), size}; }

// The CSV reader (positions, plate points): errors as values on any bytes.
inline bool csv(const std::uint8_t* data, std::size_t size) {
  for (bool comments : {true, false}) {
    auto records = parse_csv(as_text(data, size), "fuzz.csv", {comments});
    if (!records) continue;
    for (const auto& r : *records)
      for (size_t c = 0; c <= r.fields.size(); ++c) (void)csv_number(r, c, "fuzz.csv", "x");
  }
  return true;
}

// The plan, cursor and settings readers on any JSON: BadInput, never an exception; what is accepted
// round-trips.
inline bool plan(const std::uint8_t* data, std::size_t size) {
  const auto j = nlohmann::json::parse(as_text(data, size), nullptr, false);
  if (j.is_discarded()) return true;
  if (auto p = plan_from_json(j); p && !plan_from_json(plan_to_json(*p))) return false;
  if (auto c = cursor_from_json(j); c && !cursor_from_json(cursor_to_json(*c))) return false;
  (void)settings_request_from_json(j);
  if (j.is_string()) (void)phase_from_string(j.get<std::string>());
  return true;
}

// Camera strings through the driver-boundary sanitiser: always valid UTF-8 the JSON writer takes; valid
// input kept as it is.
inline bool utf8(const std::uint8_t* data, std::size_t size) {
  const std::string in(as_text(data, size));
  const std::string out = sanitize_utf8(in);
  if (!is_valid_utf8(out) || out.find('\0') != std::string::npos) return false;
  if (is_valid_utf8(in) && in.find('\0') == std::string::npos && out != in) return false;
  (void)nlohmann::json(out).dump();  // throws on invalid UTF-8
  return true;
}

// Image headers and the checks before decoding, on any file contents (the readers take paths).
inline bool image_header(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/flarerig-fuzz-image-" + std::to_string(::getpid());
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  auto h = read_image_header(path);
  (void)check_image_input(path);
  ::unlink(path.c_str());
  return !h || !*h || (**h).format.size() > 0;
}

}  // namespace flarerig::fuzz
