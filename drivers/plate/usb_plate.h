// UsbPlate: a point-source plate on USB vendor control transfers (docs/usb-plate-protocol.md).
// Hot-unplug surfaces as Disconnected from whatever call was running.
#pragma once
#include <chrono>
#include <functional>
#include <memory>

#include "drivers/plate.h"
#include "drivers/usb/usb_transport.h"

namespace flarerig {

class UsbPlate final : public Plate {
 public:
  using Opener = std::function<Result<std::unique_ptr<UsbTransport>>()>;
  struct Options {
    std::chrono::milliseconds request_timeout{1000};
    std::chrono::milliseconds move_timeout{60000};
    std::chrono::milliseconds poll_interval{50};
  };
  // `opener` makes the transport on open(): libusb by VID:PID[:SERIAL], or a fake in tests.
  explicit UsbPlate(Opener opener) : UsbPlate(std::move(opener), Options{}) {}
  UsbPlate(Opener opener, Options o) : opener_(std::move(opener)), o_(o) {}
  static std::unique_ptr<UsbPlate> for_device(std::uint16_t vid, std::uint16_t pid, std::string serial);

  Status open() override;
  void close() override;
  Result<PlateInfo> info() override;
  Status home() override;
  Status move_to(double x_mm, double y_mm) override;
  Result<PlatePosition> position() override;
  Status set_source(int index, double level) override;
  Status stop() override;

 private:
  struct Reading {
    std::uint8_t state = 0, fault = 0;
    double x = 0, y = 0;
  };
  Result<Reading> status();
  Status wait_idle(double x, double y, bool check_target);

  Opener opener_;
  Options o_;
  std::unique_ptr<UsbTransport> t_;
  PlateInfo info_;
  double travel_x_ = 0, travel_y_ = 0;
};

}  // namespace flarerig
