// The seam between the USB plate driver and libusb: vendor control transfers on endpoint 0. The real
// transport is libusb; tests use a fake that plays the plate firmware (no USB gadget on CI machines).
#pragma once
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig {

class UsbTransport {
 public:
  virtual ~UsbTransport() = default;
  // Device-to-host vendor request; returns the bytes received (at most `length`).
  virtual Result<std::vector<std::uint8_t>> control_in(std::uint8_t request, std::uint16_t value, std::uint16_t index,
                                                       std::uint16_t length, std::chrono::milliseconds timeout) = 0;
  // Host-to-device vendor request with an optional data stage.
  virtual Status control_out(std::uint8_t request, std::uint16_t value, std::uint16_t index,
                             const std::vector<std::uint8_t>& data, std::chrono::milliseconds timeout) = 0;
  virtual std::string serial() const = 0;
  virtual void close() = 0;  // releases the interface; idempotent
};

// Opens the first device with this VID:PID (and serial, if given), claims interface 0.
// Errors: NotFound (no such device), Claimed (permissions: a udev rule is missing, or another process),
// Disconnected, Timeout, Io.
Result<std::unique_ptr<UsbTransport>> open_libusb_transport(std::uint16_t vid, std::uint16_t pid,
                                                            const std::string& serial);

Error translate_libusb_error(int code, const std::string& what);

}  // namespace flarerig
