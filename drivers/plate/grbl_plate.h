// GrblPlate: an XY stage under GRBL 1.1 carrying the point source; the LED hangs on the spindle PWM.
// `ok` only means a line was accepted: move_to() returns when a `?` report says Idle at the target.
#pragma once
#include <chrono>
#include <deque>
#include <memory>
#include <string>

#include "drivers/plate.h"
#include "drivers/serial_link.h"

namespace flarerig {

class GrblPlate final : public Plate {
 public:
  struct Options {
    int baud = 115200;
    double tolerance_mm = 0.01;
    std::chrono::milliseconds reply_timeout{2000};
    std::chrono::milliseconds banner_timeout{3000};
    std::chrono::milliseconds homing_timeout{60000};
    std::chrono::milliseconds poll_interval{200};  // GRBL asks for <= 5 Hz status polling
  };
  explicit GrblPlate(std::string path) : GrblPlate(std::move(path), Options{}) {}
  GrblPlate(std::string path, Options options) : path_(std::move(path)), o_(options) {}

  Status open() override;
  void close() override;
  Result<PlateInfo> info() override;
  Status home() override;
  Status move_to(double x_mm, double y_mm) override;
  Result<PlatePosition> position() override;
  Status set_source(int index, double level) override;
  Status stop() override;

  std::string state() const { return state_; }  // as of the last status report

 private:
  Status command(const std::string& line, std::chrono::milliseconds timeout);
  Status refresh_status();
  // Handles a line that is not the answer being waited for; returns an error for alarms and resets.
  Status on_pushed(const std::string& line);
  Status wait_for_banner();
  Status require_open() const;

  std::string path_;
  Options o_;
  std::unique_ptr<SerialLink> link_;
  std::deque<size_t> in_flight_;  // characters of lines sent and not yet acknowledged (<= 127 in RX buffer)
  std::string version_ = "GRBL";
  bool homing_enabled_ = false;
  double max_x_ = 0, max_y_ = 0, max_rate_mm_min_ = 500;
  std::string state_ = "Unknown";
  double mpos_x_ = 0, mpos_y_ = 0, wco_x_ = 0, wco_y_ = 0;
  int last_alarm_ = 0;
  bool reset_seen_ = false;
};

}  // namespace flarerig
