// Texts after the GRBL 1.1 documentation (doc/csv/error_codes_en_US.csv, alarm_codes_en_US.csv).
#include "drivers/plate/grbl_codes.h"

#include <array>

namespace flarerig {

std::string grbl_error_text(int code) {
  static const std::array<const char*, 39> t = {
      "",
      "G-code words consist of a letter and a value; the letter was not found",
      "numeric value format is not valid or missing an expected value",
      "GRBL '$' system command was not recognized or supported",
      "negative value received for an expected positive value",
      "homing cycle is not enabled via settings ($22)",
      "minimum step pulse time must be greater than 3 usec",
      "EEPROM read failed; reset and restored to default values",
      "GRBL '$' command cannot be used unless GRBL is idle",
      "G-code locked out during alarm or jog state (home with $H or unlock with $X)",
      "soft limits cannot be enabled without homing also enabled",
      "max characters per line exceeded; the line was not processed",
      "GRBL '$' setting value exceeds the maximum step rate supported",
      "safety door detected as opened and door state initiated",
      "build info or startup line exceeded EEPROM line length limit",
      "jog target exceeds machine travel; the jog command was ignored",
      "jog command with no '=' or contains prohibited g-code",
      "laser mode requires PWM output",
      "",
      "",
      "unsupported or invalid g-code command found in block",
      "more than one g-code command from the same modal group found in block",
      "feed rate has not yet been set or is undefined",
      "g-code command in block requires an integer value",
      "two g-code commands that both require the use of the XYZ axis words were detected",
      "a g-code word was repeated in the block",
      "a g-code command implicitly or explicitly requires XYZ axis words, but none were detected",
      "N line number value is not within the valid range of 1 - 9,999,999",
      "a g-code command was sent, but is missing some required P or L value words",
      "GRBL supports six work coordinate systems G54-G59; G59.1, G59.2 and G59.3 are not supported",
      "the G53 g-code command requires either a G0 seek or G1 feed motion mode to be active",
      "there are unused axis words in the block and G80 motion mode cancel is active",
      "a G2 or G3 arc was commanded but there are no XYZ axis words in the selected plane",
      "the motion command has an invalid target",
      "a G2 or G3 arc, traced with the radius definition, had a mathematical error",
      "a G2 or G3 arc, traced with the offset definition, is missing the IJK offset word",
      "there are unused, leftover G-code words that aren't used by any command in the block",
      "the G43.1 dynamic tool length offset command cannot apply an offset to an axis other than its configured axis",
      "tool number greater than max supported value"};
  if (code > 0 && code < static_cast<int>(t.size()) && t[static_cast<size_t>(code)][0])
    return t[static_cast<size_t>(code)];
  return "unknown GRBL error";
}

std::string grbl_alarm_text(int code) {
  static const std::array<const char*, 11> t = {
      "",
      "hard limit triggered; machine position is likely lost, re-homing is highly recommended",
      "soft limit: the target exceeds machine travel; machine position retained, unlock with $X",
      "reset while in motion; machine position is likely lost, re-homing is highly recommended",
      "probe fail: the probe is not in the expected initial state",
      "probe fail: the probe did not contact the workpiece",
      "homing fail: reset during the homing cycle",
      "homing fail: the safety door was opened during the homing cycle",
      "homing fail: cycle failed to clear the limit switch when pulling off",
      "homing fail: could not find the limit switch within the search distance",
      "homing fail: on dual axis machines, could not find the second limit switch"};
  if (code > 0 && code < static_cast<int>(t.size())) return t[static_cast<size_t>(code)];
  return "unknown GRBL alarm";
}

}  // namespace flarerig
