#include "drivers/plate/grbl_replies.h"

#include <array>
#include <charconv>
#include <cmath>

namespace flarerig {
namespace {

bool starts_with(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

// A finite number at the start of `s` (what follows it is ignored, as GRBL 0.9's "$0=10 (step pulse, usec)").
std::optional<double> finite_number(std::string_view s) {
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end == s.data() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// "x,y[,z...]": the first two of a list of finite numbers.
std::optional<GrblXY> parse_xy(std::string_view s) {
  const size_t c1 = s.find(',');
  if (c1 == std::string_view::npos) return std::nullopt;
  const size_t c2 = s.find(',', c1 + 1);
  const auto x = finite_number(s.substr(0, c1));
  const auto y = finite_number(s.substr(c1 + 1, c2 == std::string_view::npos ? std::string_view::npos : c2 - c1 - 1));
  if (!x || !y) return std::nullopt;
  return GrblXY{*x, *y};
}

// A code GRBL sends after "error:" / "ALARM:": a small decimal number; 0 for anything else.
int code_of(std::string_view s) {
  int v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end == s.data() || v < 0 || v > 999) return 0;
  return v;
}

}  // namespace

bool is_grbl_state(std::string_view state) {
  static constexpr std::array<std::string_view, 9> states = {"Idle", "Run",   "Hold", "Jog",  "Alarm",
                                                             "Door", "Check", "Home", "Sleep"};
  for (auto s : states)
    if (s == state) return true;
  return false;
}

std::optional<GrblStatusReport> parse_grbl_status(std::string_view line) {
  if (line.size() < 3 || line.front() != '<' || line.back() != '>') return std::nullopt;
  const std::string_view body = line.substr(1, line.size() - 2);
  size_t bar = body.find('|');
  GrblStatusReport r;
  std::string_view state = body.substr(0, bar);
  state = state.substr(0, state.find(':'));  // "Hold:0"
  if (!is_grbl_state(state)) return std::nullopt;
  r.state = std::string(state);
  while (bar != std::string_view::npos) {
    const size_t next = body.find('|', bar + 1);
    const std::string_view field =
        body.substr(bar + 1, next == std::string_view::npos ? std::string_view::npos : next - bar - 1);
    if (starts_with(field, "MPos:")) r.mpos = parse_xy(field.substr(5));
    if (starts_with(field, "WCO:")) r.wco = parse_xy(field.substr(4));
    bar = next;
  }
  return r;
}

std::optional<int> parse_grbl_error(std::string_view line) {
  if (!starts_with(line, "error:")) return std::nullopt;
  return code_of(line.substr(6));
}

std::optional<int> parse_grbl_alarm(std::string_view line) {
  if (!starts_with(line, "ALARM:")) return std::nullopt;
  return code_of(line.substr(6));
}

std::optional<std::string> parse_grbl_banner(std::string_view line) {
  if (!starts_with(line, "Grbl ")) return std::nullopt;
  return std::string(line.substr(0, line.find(' ', 5)));
}

std::optional<GrblSetting> parse_grbl_setting(std::string_view line) {
  if (!starts_with(line, "$")) return std::nullopt;
  const size_t eq = line.find('=');
  if (eq == std::string_view::npos) return std::nullopt;
  GrblSetting s;
  const std::string_view key = line.substr(1, eq - 1);
  const auto [end, ec] = std::from_chars(key.data(), key.data() + key.size(), s.key);
  if (ec != std::errc() || end != key.data() + key.size() || key.empty()) return std::nullopt;
  const auto value = finite_number(line.substr(eq + 1));
  if (!value) return std::nullopt;
  s.value = *value;
  return s;
}

}  // namespace flarerig
