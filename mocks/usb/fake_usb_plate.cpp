#include "mocks/usb/fake_usb_plate.h"

#include <cmath>

#include "drivers/plate/usb_plate_protocol.h"

namespace flarerig::sim {
namespace {

void put16(std::vector<std::uint8_t>& b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v & 0xff));
  b.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put32(std::vector<std::uint8_t>& b, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(u >> (8 * i)));
}
std::int32_t le32(const std::vector<std::uint8_t>& b, size_t at) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(b[at]) | static_cast<std::uint32_t>(b[at + 1]) << 8 |
                                   static_cast<std::uint32_t>(b[at + 2]) << 16 |
                                   static_cast<std::uint32_t>(b[at + 3]) << 24);
}

}  // namespace

Status FakeUsbPlate::common(std::uint8_t request) {
  s_->requests.push_back(request);
  const auto now = std::chrono::steady_clock::now();
  s_->motion.advance(std::chrono::duration<double>(now - s_->last).count());
  s_->last = now;
  if (s_->homing && !s_->motion.moving()) {
    s_->homing = false;
    s_->homed = true;
  }
  if (s_->unplugged)
    return fail(ErrorCode::Disconnected,
                "USB request: No such device (it may have been disconnected) (the plate was unplugged)", true);
  if (s_->timeouts > 0) {
    --s_->timeouts;
    return fail(ErrorCode::Timeout, "USB request: Operation timed out", true);
  }
  return {};
}

Result<std::vector<std::uint8_t>> FakeUsbPlate::control_in(std::uint8_t request, std::uint16_t, std::uint16_t,
                                                           std::uint16_t length, std::chrono::milliseconds) {
  std::lock_guard lock(s_->mutex);
  if (auto c = common(request); !c) return std::unexpected(c.error());
  std::vector<std::uint8_t> b;
  if (request == usb_plate::kGetInfo) {
    b = {1, static_cast<std::uint8_t>(s_->cols), static_cast<std::uint8_t>(s_->rows), 1};
    put16(b, 12500);  // pitch 12.5 mm
    put16(b, 120);
    put16(b, 80);
    put16(b, 0);
  } else if (request == usb_plate::kGetStatus) {
    const std::uint8_t state = s_->fault                             ? usb_plate::kFault
                               : (s_->motion.moving() || s_->homing) ? usb_plate::kMoving
                               : !s_->homed                          ? usb_plate::kNotHomed
                                                                     : usb_plate::kIdle;
    b = {state, static_cast<std::uint8_t>(s_->fault), 0, 0};
    put32(b, static_cast<std::int32_t>(std::lround(s_->motion.x * 1000)));
    put32(b, static_cast<std::int32_t>(std::lround(s_->motion.y * 1000)));
  } else {
    return fail(ErrorCode::Protocol, "USB request: Pipe error (the plate stalled the request)");
  }
  if (b.size() > length) b.resize(length);
  return b;
}

Status FakeUsbPlate::control_out(std::uint8_t request, std::uint16_t value, std::uint16_t index,
                                 const std::vector<std::uint8_t>& data, std::chrono::milliseconds) {
  std::lock_guard lock(s_->mutex);
  if (auto c = common(request); !c) return c;
  switch (request) {
    case usb_plate::kSetLed:
      if (index == usb_plate::kAllLeds) {
        for (auto& l : s_->leds) l = value;
      } else if (index < s_->leds.size())
        s_->leds[index] = value;
      else
        return fail(ErrorCode::Protocol, "USB request: Pipe error");
      return {};
    case usb_plate::kMove:
      if (data.size() != 8) return fail(ErrorCode::Protocol, "USB request: Pipe error");
      if (s_->fault) return {};  // a faulted stage ignores moves; GET_STATUS says FAULT
      s_->motion.set_target(le32(data, 0) / 1000.0, le32(data, 4) / 1000.0);
      return {};
    case usb_plate::kHome:
      s_->fault = 0;
      s_->homing = true;
      s_->motion.set_target(0, 0);
      return {};
    case usb_plate::kStop:
      s_->motion.stop_here();
      for (auto& l : s_->leds) l = 0;
      return {};
    default:
      return fail(ErrorCode::Protocol, "USB request: Pipe error");
  }
}

}  // namespace flarerig::sim
