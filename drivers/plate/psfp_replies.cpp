#include "drivers/plate/psfp_replies.h"

#include <charconv>
#include <cmath>
#include <vector>

namespace flarerig {
namespace {

bool starts_with(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

// The line's words, split at spaces and tabs.
std::vector<std::string_view> words_of(std::string_view s) {
  std::vector<std::string_view> w;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    const size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t') ++i;
    if (i > start) w.push_back(s.substr(start, i - start));
  }
  return w;
}

template <class T>
std::optional<T> whole_number(std::string_view s) {
  T v{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  if constexpr (std::is_floating_point_v<T>)
    if (!std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace

PsfpLine classify_psfp_line(std::string_view line) {
  PsfpLine l;
  if (starts_with(line, "EVT ")) {
    l.kind = line.find("RESET") != std::string_view::npos ? PsfpLineKind::Reset : PsfpLineKind::Event;
    return l;
  }
  if (starts_with(line, "ERR ")) {
    l.kind = PsfpLineKind::Error;
    l.text = std::string(line.substr(4));
    const std::string_view code =
        line.substr(4, line.find(' ', 4) == std::string_view::npos ? std::string_view::npos : line.find(' ', 4) - 4);
    const auto n = whole_number<int>(code);
    l.err = n && *n >= 0 && *n <= 999 ? *n : 0;
    return l;
  }
  if (starts_with(line, "OK") || starts_with(line, "POS ") || starts_with(line, "STAT ") || starts_with(line, "PSFP "))
    l.kind = PsfpLineKind::Reply;
  return l;
}

std::optional<PsfpIdentity> parse_psfp_id(std::string_view line) {
  if (!starts_with(line, "PSFP ")) return std::nullopt;  // at the line's start, as classify_psfp_line has it
  const auto w = words_of(line);
  if (w.size() < 5) return std::nullopt;
  PsfpIdentity id;
  const auto version = whole_number<int>(w[1]);
  if (!version) return std::nullopt;
  id.version = *version;
  id.model = std::string(w[2]);
  id.serial = std::string(w[3]);
  const size_t x = w[4].find('x');
  if (x == std::string_view::npos) return std::nullopt;
  const auto cols = whole_number<int>(w[4].substr(0, x)), rows = whole_number<int>(w[4].substr(x + 1));
  if (!cols || !rows || *cols < 1 || *rows < 1 || *cols > kPsfpMaxGridSide || *rows > kPsfpMaxGridSide)
    return std::nullopt;
  id.cols = *cols;
  id.rows = *rows;
  if (w.size() > 5) {
    const auto pitch = whole_number<double>(w[5]);
    if (!pitch || *pitch < 0) return std::nullopt;
    id.pitch_mm = *pitch;
  }
  return id;
}

std::optional<PlatePosition> parse_psfp_position(std::string_view line) {
  if (!starts_with(line, "POS ")) return std::nullopt;
  const auto w = words_of(line);
  if (w.size() < 3) return std::nullopt;
  const auto x = whole_number<double>(w[1]), y = whole_number<double>(w[2]);
  if (!x || !y) return std::nullopt;
  return PlatePosition{*x, *y};
}

}  // namespace flarerig
