// A plate speaking PSFP 1 (docs/psfp-protocol.md): an LED matrix and/or a stepper XY stage.
#pragma once
#include <vector>

#include "mocks/firmware/pty_firmware.h"
#include "mocks/firmware/stage_motion.h"

namespace flarerig::sim {

struct PsfpOptions {
  std::string model = "simplate";
  std::string serial = "PSFP0001";
  int cols = 8, rows = 6;
  double pitch_mm = 10.0;
  bool has_stage = true;
  double travel_x = 150, travel_y = 100;
  bool needs_home = true;  // MOVE answers ERR 4 until HOME
};

class PsfpFirmware final : public PtyFirmware {
 public:
  explicit PsfpFirmware(PsfpOptions o = {}) : o_(o), leds_(static_cast<size_t>(o.cols * o.rows), 0) {}
  std::vector<int> leds();            // level of every LED, row-major
  std::pair<double, double> stage();  // stage position, mm
  const PsfpOptions& options() const { return o_; }
  void fault_motion(int code);  // the stage stalls: the pending MOVE answers ERR 5, STAT says FAULT
  void push_event(const std::string& text);
  void reset_mid_move();  // the board restarts: pending MOVE never answers, EVT RESET, homing lost

 protected:
  void on_line(const std::string& line) override;
  void on_tick(std::chrono::steady_clock::time_point now) override;

 private:
  PsfpOptions o_;
  StageMotion m_;
  std::vector<int> leds_;
  bool homed_ = false, moving_ = false, homing_ = false;
  int fault_ = 0, pending_fault_ = 0;
  bool pending_reset_ = false;
  std::vector<std::string> pending_events_;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace flarerig::sim
