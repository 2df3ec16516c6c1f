// GRBL 1.1 error:N and ALARM:N codes -> what they mean, for messages a lab user can act on.
#pragma once
#include <string>

namespace flarerig {

std::string grbl_error_text(int code);
std::string grbl_alarm_text(int code);

}  // namespace flarerig
