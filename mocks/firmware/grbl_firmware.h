// GRBL 1.1h as a stage controller sees it: banner on reset, `ok` / `error:N` per line (ok = accepted, not
// arrived), `?` status reports, `!` hold, `~` resume, 0x18 soft reset, `$H` homing, `$X` unlock, soft
// limits, `M3 S<n>` / `M5` for the LED (spindle PWM), pushed ALARM:N and [MSG:...] lines.
#pragma once
#include "mocks/firmware/pty_firmware.h"
#include "mocks/firmware/stage_motion.h"

namespace flarerig::sim {

struct GrblOptions {
  bool homing_enabled = true;                     // $22: boots in Alarm until $H (or $X)
  bool soft_limits = true;                        // $20
  double max_travel_x = 200, max_travel_y = 150;  // $130, $131 (mm)
  double homing_seconds = 0.3;
  double wco_x = 0, wco_y = 0;  // work coordinate offset (WPos = MPos - WCO)
};

class GrblFirmware final : public PtyFirmware {
 public:
  explicit GrblFirmware(GrblOptions o = {}) : o_(o) {}
  // Faults of the board itself (link faults: inject()).
  void push_alarm(int code);  // e.g. a limit switch: ALARM:1, motion stops, state Alarm
  void reset_mid_move();      // the board resets (brown-out): banner, position lost, Alarm
  int spindle();              // last S value while M3 is on, 0 when off
  std::string state_name();

 protected:
  void on_line(const std::string& line) override;
  void on_realtime(char c) override;
  bool is_realtime(char c) const override { return c == '?' || c == '!' || c == '~' || c == 0x18; }
  void on_tick(std::chrono::steady_clock::time_point now) override;

 private:
  enum class State { Idle, Run, Hold, Alarm, Home };
  void banner();
  void status_report();
  void reply_settings();
  GrblOptions o_;
  StageMotion m_;
  State state_ = State::Idle;
  bool booted_ = false;
  int spindle_ = 0;
  bool spindle_on_ = false;
  double homing_left_ = 0;
  std::chrono::steady_clock::time_point last_{};
  int pending_alarm_ = 0;
  bool pending_reset_ = false;
};

}  // namespace flarerig::sim
