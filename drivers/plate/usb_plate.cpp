#include "drivers/plate/usb_plate.h"

#include <cmath>
#include <thread>

#include <fmt/format.h>

#include "drivers/plate/usb_plate_protocol.h"

namespace flarerig {
namespace {

std::int32_t le32(const std::vector<std::uint8_t>& b, size_t at) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(b[at]) | static_cast<std::uint32_t>(b[at + 1]) << 8 |
                                   static_cast<std::uint32_t>(b[at + 2]) << 16 |
                                   static_cast<std::uint32_t>(b[at + 3]) << 24);
}
std::uint16_t le16(const std::vector<std::uint8_t>& b, size_t at) {
  return static_cast<std::uint16_t>(b[at] | b[at + 1] << 8);
}
void put32(std::vector<std::uint8_t>& b, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(u >> (8 * i)));
}

}  // namespace

std::unique_ptr<UsbPlate> UsbPlate::for_device(std::uint16_t vid, std::uint16_t pid, std::string serial) {
  return std::make_unique<UsbPlate>([vid, pid, serial] { return open_libusb_transport(vid, pid, serial); });
}

Status UsbPlate::open() {
  if (t_) return {};
  auto t = opener_();
  if (!t) return std::unexpected(t.error());
  t_ = std::move(*t);
  auto b = t_->control_in(usb_plate::kGetInfo, 0, 0, usb_plate::kInfoLength, o_.request_timeout);
  if (!b) {
    close();
    return std::unexpected(b.error());
  }
  if (b->size() < usb_plate::kInfoLength) {
    close();
    return fail(ErrorCode::Protocol, fmt::format("USB plate GET_INFO returned {} bytes, expected 12", b->size()));
  }
  if ((*b)[0] != 1) {
    close();
    return fail(ErrorCode::Unsupported, fmt::format("USB plate speaks protocol {}, this flarerig speaks 1", (*b)[0]));
  }
  info_ = PlateInfo{"usb-plate", t_->serial(), (*b)[1], (*b)[2], le16(*b, 4) / 1000.0, ((*b)[3] & 1) != 0};
  travel_x_ = le16(*b, 6);
  travel_y_ = le16(*b, 8);
  return {};
}

void UsbPlate::close() {
  if (t_) t_->close();
  t_.reset();
}

Result<PlateInfo> UsbPlate::info() {
  if (!t_) return fail(ErrorCode::Disconnected, "USB plate is not open");
  return info_;
}

Result<UsbPlate::Reading> UsbPlate::status() {
  if (!t_) return fail(ErrorCode::Disconnected, "USB plate is not open");
  auto b = t_->control_in(usb_plate::kGetStatus, 0, 0, usb_plate::kStatusLength, o_.request_timeout);
  if (!b) return std::unexpected(b.error());
  if (b->size() < usb_plate::kStatusLength)
    return fail(ErrorCode::Protocol, "short GET_STATUS reply from the USB plate");
  return Reading{(*b)[0], (*b)[1], le32(*b, 4) / 1000.0, le32(*b, 8) / 1000.0};
}

Status UsbPlate::wait_idle(double x, double y, bool check_target) {
  const auto deadline = std::chrono::steady_clock::now() + o_.move_timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto s = status();
    if (!s) return std::unexpected(s.error());
    if (s->state == usb_plate::kFault)
      return fail(ErrorCode::Alarm, fmt::format("the USB plate reports motion fault {}: home it again", s->fault));
    if (s->state == usb_plate::kIdle) {
      if (check_target && std::hypot(s->x - x, s->y - y) > 0.002)
        return fail(
            ErrorCode::Protocol,
            fmt::format("the USB plate stopped at ({:.3f}, {:.3f}), not at ({:.3f}, {:.3f})", s->x, s->y, x, y));
      return {};
    }
    if (interrupted()) {
      if (auto st = stop(); !st) return st;
      return fail(ErrorCode::Interrupted, "the USB plate's move was interrupted: it stopped");
    }
    std::this_thread::sleep_for(o_.poll_interval);
  }
  return fail(ErrorCode::Timeout, "the USB plate did not come to rest in time", true);
}

Status UsbPlate::home() {
  if (!t_) return fail(ErrorCode::Disconnected, "USB plate is not open");
  if (auto s = t_->control_out(usb_plate::kHome, 0, 0, {}, o_.request_timeout); !s) return s;
  return wait_idle(0, 0, false);
}

Status UsbPlate::move_to(double x, double y) {
  if (!t_) return fail(ErrorCode::Disconnected, "USB plate is not open");
  if (!info_.can_move) return fail(ErrorCode::Unsupported, "this USB plate has no stage");
  if (x < 0 || y < 0 || x > travel_x_ || y > travel_y_)
    return fail(ErrorCode::BadInput, fmt::format("({:g}, {:g}) mm is outside the plate travel 0..{:g} x 0..{:g} mm", x,
                                                 y, travel_x_, travel_y_));
  auto now = status();
  if (!now) return std::unexpected(now.error());
  if (now->state == usb_plate::kNotHomed)
    return fail(ErrorCode::Alarm, "the USB plate is not homed since power-on: home it first");
  std::vector<std::uint8_t> data;
  put32(data, static_cast<std::int32_t>(std::lround(x * 1000)));
  put32(data, static_cast<std::int32_t>(std::lround(y * 1000)));
  if (auto s = t_->control_out(usb_plate::kMove, 0, 0, data, o_.request_timeout); !s) return s;
  return wait_idle(x, y, true);
}

Result<PlatePosition> UsbPlate::position() {
  auto s = status();
  if (!s) return std::unexpected(s.error());
  return PlatePosition{s->x, s->y};
}

Status UsbPlate::set_source(int index, double level) {
  if (!t_) return fail(ErrorCode::Disconnected, "USB plate is not open");
  if (!(level >= 0 && level <= 1)) return fail(ErrorCode::BadInput, "source level must be 0..1");
  if (index >= info_.led_columns * info_.led_rows)
    return fail(ErrorCode::BadInput, fmt::format("LED {} does not exist on this plate", index));
  return t_->control_out(usb_plate::kSetLed, static_cast<std::uint16_t>(std::lround(level * 4095)),
                         index < 0 ? usb_plate::kAllLeds : static_cast<std::uint16_t>(index), {}, o_.request_timeout);
}

Status UsbPlate::stop() {
  if (!t_) return fail(ErrorCode::Disconnected, "USB plate is not open");
  return t_->control_out(usb_plate::kStop, 0, 0, {}, o_.request_timeout);
}

}  // namespace flarerig
