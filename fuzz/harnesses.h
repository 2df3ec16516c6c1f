// The fuzz harnesses, shared by the libFuzzer targets (fuzz/*_fuzz.cpp, built by `./run.sh fuzz`) and the
// unit test that replays tests/fuzz-regressions/ in the normal build. Each returns false when an invariant
// is broken (the fuzz targets trap on it); a crash or an exception is a finding by itself.
#pragma once
#include <unistd.h>

#include <cstddef>
#include <cmath>
#include <cstdint>
#include <algorithm>
#include <fstream>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "daemon/api/request_line.h"
#include "daemon/engine/kinds/capture/plan.h"
#include "drivers/core/csv.h"
#include "drivers/core/image_limits.h"
#include "drivers/core/utf8.h"
#include "drivers/plate/grbl_replies.h"
#include "drivers/plate/psfp_replies.h"
#include "mocks/ptpip/ptp_codec.h"
#include "mocks/ptpip/ptp_properties.h"

namespace flarerig::fuzz {

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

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

// One socket request line, as JsonLineServer answers it (parse, check the parameters, reply; the engine
// stands in as "queued"): every line gets exactly one reply, which the JSON writer takes and which parses
// back to itself, echoing the request's id.
inline bool request_line(const std::uint8_t* data, std::size_t size) {
  const auto req = parse_request_line(as_text(data, size));
  nlohmann::json reply;
  if (!req) {
    if (req.error().error.code != ErrorCode::BadInput || req.error().error.message.empty()) return false;
    reply = error_reply(req.error().id, std::string(to_string(req.error().error.code)), req.error().error.message);
  } else {
    if (!req->params.is_object()) return false;
    Result<nlohmann::json> result = nlohmann::json{{"pong", true}};
    if (auto s = check_request_params(req->method, req->params); !s)
      result = std::unexpected(s.error());
    else if (req->method != "ping")
      result = nlohmann::json{{"state", "idle"}, {"queued", req->method}};
    reply = reply_to(req->id, result);
    if (reply["id"] != req->id) return false;
  }
  const std::string line = reply.dump();                   // throws on invalid UTF-8
  if (line.find('\n') != std::string::npos) return false;  // one reply, one line
  const auto back = nlohmann::json::parse(line, nullptr, false);
  if (back.is_discarded() || back != reply || !back["ok"].is_boolean()) return false;
  if (!back["ok"].get<bool>() && !(back["error"]["code"].is_string() && back["error"]["message"].is_string()))
    return false;
  return true;
}

// Each line of the input (split at '\n', as the serial link does; a trailing '\r' cut) through every GRBL
// reply reader: what is accepted holds finite numbers and a known state.
inline bool grbl_reply(const std::uint8_t* data, std::size_t size) {
  std::string_view rest = as_text(data, size);
  for (;;) {
    const size_t nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (auto r = parse_grbl_status(line)) {
      if (!is_grbl_state(r->state)) return false;
      for (const auto& xy : {r->mpos, r->wco})
        if (xy && !(std::isfinite(xy->x) && std::isfinite(xy->y))) return false;
    }
    for (auto code : {parse_grbl_error(line), parse_grbl_alarm(line)})
      if (code && (*code < 0 || *code > 999)) return false;
    if (auto b = parse_grbl_banner(line); b && (b->rfind("Grbl ", 0) != 0 || b->size() > line.size())) return false;
    if (auto st = parse_grbl_setting(line); st && !std::isfinite(st->value)) return false;
    if (nl == std::string_view::npos) return true;
    rest.remove_prefix(nl + 1);
  }
}

// Each line through the PSFP reply readers: an accepted identity has a grid whose LED count fits an int and
// a finite pitch >= 0, an accepted position finite numbers; an error line's code is one the protocol can send.
inline bool psfp_reply(const std::uint8_t* data, std::size_t size) {
  std::string_view rest = as_text(data, size);
  for (;;) {
    const size_t nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const PsfpLine l = classify_psfp_line(line);
    if (l.err < 0 || l.err > 999 || (l.kind != PsfpLineKind::Error && (l.err != 0 || !l.text.empty()))) return false;
    if (auto id = parse_psfp_id(line)) {
      if (id->cols < 1 || id->rows < 1 || id->cols > kPsfpMaxGridSide || id->rows > kPsfpMaxGridSide) return false;
      if (!std::isfinite(id->pitch_mm) || id->pitch_mm < 0 || classify_psfp_line(line).kind != PsfpLineKind::Reply)
        return false;
    }
    if (auto p = parse_psfp_position(line); p && !(std::isfinite(p->x_mm) && std::isfinite(p->y_mm))) return false;
    if (nl == std::string_view::npos) return true;
    rest.remove_prefix(nl + 1);
  }
}

// A byte stream a PTP/IP client could send, cut into packets and decoded as the simulator does: the
// framing takes exactly what packet() gives back, a command request of exact length re-encodes to its
// bytes, and a property value set from any data stays one of the property's choices.
inline bool ptpip(const std::uint8_t* data, std::size_t size) {
  using namespace ptpip;
  Bytes stream(data, data + size);
  static PropertySet props;
  for (;;) {
    const Bytes before = stream;
    auto p = take_packet(stream);
    if (!p) return before.size() >= 8;  // only a complete bad header is refused
    if (!*p) return stream == before;   // waiting for more takes nothing
    const Bytes again = packet((*p)->type, (*p)->payload);
    if (before.size() < again.size() || !std::equal(again.begin(), again.end(), before.begin())) return false;
    if (stream.size() != before.size() - again.size()) return false;
    const Bytes& body = (*p)->payload;
    if (auto c = decode_command_request(body)) {
      if (c->params.size() > 5) return false;
      if (body.size() == 10 + 4 * c->params.size() && encode_command_request(*c) != body) return false;
    } else if (body.size() >= 10) {
      return false;
    }
    if (auto d = decode_data_chunk(body); d ? d->data.size() + 4 != body.size() : body.size() >= 4) return false;
    for (std::uint16_t code : props.codes()) {
      const std::uint16_t rc = props.set(code, body);
      const Property* prop = props.find(code);
      if (rc != 0x2001 && rc != 0x201C && rc != 0x200C) return false;
      if (std::find(prop->choices.begin(), prop->choices.end(), prop->current) == prop->choices.end()) return false;
    }
  }
}

}  // namespace flarerig::fuzz
