// The lines a GRBL 1.1 controller sends, read into values (GrblPlate acts on them; the unit tests and the
// fuzz target fuzz/grbl_reply_fuzz.cpp feed them any bytes). What is accepted is well-formed: finite
// numbers and one of GRBL's machine states; anything else is nothing (line noise, a garbled report).
#pragma once
#include <optional>
#include <string>
#include <string_view>

namespace flarerig {

// GRBL 1.1 machine states, as a status report names them (sub-states such as "Hold:0" cut at ':').
bool is_grbl_state(std::string_view state);

struct GrblXY {
  double x = 0, y = 0;
};

// "<Idle|MPos:1.000,2.000,0.000|FS:0,0|WCO:0.000,0.000,0.000>": the state, and the machine position and
// work offset when present (the last field of each kind counts). nullopt when the line is not a report
// or names no known state.
struct GrblStatusReport {
  std::string state;
  std::optional<GrblXY> mpos, wco;
};
std::optional<GrblStatusReport> parse_grbl_status(std::string_view line);

// The N of "error:N" / "ALARM:N" (0 when it is not a number GRBL could send), nullopt for other lines.
std::optional<int> parse_grbl_error(std::string_view line);
std::optional<int> parse_grbl_alarm(std::string_view line);

// "Grbl 1.1h ['$' for help]" -> "Grbl 1.1h"; nullopt for other lines.
std::optional<std::string> parse_grbl_banner(std::string_view line);

// "$130=150.000" -> {130, 150}: a setting listed by `$$`, with a finite value.
struct GrblSetting {
  int key = 0;
  double value = 0;
};
std::optional<GrblSetting> parse_grbl_setting(std::string_view line);

}  // namespace flarerig
