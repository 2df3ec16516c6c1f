// PsfpPlate: a plate speaking PSFP 1 (docs/psfp-protocol.md) — an LED matrix, a stepper XY stage, or both.
#pragma once
#include <chrono>
#include <memory>
#include <string>

#include "drivers/plate.h"
#include "drivers/serial_link.h"

namespace flarerig {

class PsfpPlate final : public Plate {
 public:
  struct Options {
    int baud = 115200;
    std::chrono::milliseconds reply_timeout{2000};
    std::chrono::milliseconds move_timeout{60000};
  };
  explicit PsfpPlate(std::string path) : PsfpPlate(std::move(path), Options{}) {}
  PsfpPlate(std::string path, Options o) : path_(std::move(path)), o_(o) {}

  Status open() override;
  void close() override;
  Result<PlateInfo> info() override;
  Status home() override;
  Status move_to(double x_mm, double y_mm) override;
  Result<PlatePosition> position() override;
  Status set_source(int index, double level) override;
  Status stop() override;

 private:
  // Sends one command and returns its one reply line (EVT lines are logged and skipped; ERR is an error).
  // `interruptible`: a MOVE / HOME wait that an Interrupt may cut short (STOP is sent, Interrupted returned).
  Result<std::string> request(const std::string& line, std::chrono::milliseconds timeout, bool interruptible = false);
  Status stop_after_interrupt(const std::string& line);

  std::string path_;
  Options o_;
  std::unique_ptr<SerialLink> link_;
  PlateInfo info_;
};

}  // namespace flarerig
