// Camera config values are text ("1/60", "f/8", "400", "35 mm"); these parse and choose them.
#pragma once
#include <optional>
#include <string>
#include <vector>

namespace flarerig {

std::optional<double> parse_shutter_text(const std::string& text);   // seconds; "1/60", "2.5", "30\"", "bulb" -> none
std::optional<double> parse_aperture_text(const std::string& text);  // f-number; "f/8", "8", "F8.0"
std::optional<double> parse_number_text(const std::string& text);    // "400", "35 mm", "Auto" -> none

// The choice whose parsed value is within 1 % of `value`, or none.
std::optional<std::string> choose_value(const std::vector<std::string>& choices, double value,
                                        std::optional<double> (*parse)(const std::string&));

}  // namespace flarerig
