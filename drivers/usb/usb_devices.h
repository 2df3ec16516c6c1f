// USB enumeration through libusb (the USB plate driver of the devices issue builds on it).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig {

struct UsbDeviceInfo {
  std::uint16_t vid = 0, pid = 0;
  int bus = 0, address = 0;
  int device_class = 0;
  std::string product;  // empty when the descriptor cannot be read without permissions
};

Result<std::vector<UsbDeviceInfo>> list_usb_devices();

// "VID:PID" in hex ("16c0:05dc") -> numbers; BadInput otherwise.
Result<std::pair<std::uint16_t, std::uint16_t>> parse_vid_pid(const std::string& text);

}  // namespace flarerig
