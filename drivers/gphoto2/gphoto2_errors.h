// libgphoto2 result codes -> flarerig errors, with the operator hint for the known traps.
#pragma once
#include <string>

#include "drivers/core/error.h"

namespace flarerig {

// `what` names the operation ("capture", "open camera on usb:001,004", ...).
Error translate_gphoto2_error(int gp_result, const std::string& what);

}  // namespace flarerig
