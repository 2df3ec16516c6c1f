// A USB plate's firmware behind the UsbTransport seam: answers the vendor requests of
// docs/usb-plate-protocol.md, moves with rough acceleration in real time, records every request,
// and can be unplugged, made to time out, or stalled.
#pragma once
#include <chrono>
#include <memory>
#include <mutex>
#include <vector>

#include "drivers/usb/usb_transport.h"
#include "mocks/firmware/stage_motion.h"

namespace flarerig::sim {

struct FakeUsbPlateState {
  std::mutex mutex;
  StageMotion motion;
  bool homed = false, homing = false, unplugged = false;
  int timeouts = 0;  // the next N requests time out
  int fault = 0;     // motion fault code (stall)
  int cols = 8, rows = 4;
  std::vector<int> leds = std::vector<int>(32, 0);
  std::vector<int> requests;  // bRequest of every transfer, in order
  std::chrono::steady_clock::time_point last = std::chrono::steady_clock::now();
};

class FakeUsbPlate final : public UsbTransport {
 public:
  explicit FakeUsbPlate(std::shared_ptr<FakeUsbPlateState> s) : s_(std::move(s)) {}
  Result<std::vector<std::uint8_t>> control_in(std::uint8_t request, std::uint16_t value, std::uint16_t index,
                                               std::uint16_t length, std::chrono::milliseconds timeout) override;
  Status control_out(std::uint8_t request, std::uint16_t value, std::uint16_t index,
                     const std::vector<std::uint8_t>& data, std::chrono::milliseconds timeout) override;
  std::string serial() const override { return "FAKEUSB1"; }
  void close() override {}

 private:
  Status common(std::uint8_t request);  // time, unplug, timeouts
  std::shared_ptr<FakeUsbPlateState> s_;
};

}  // namespace flarerig::sim
