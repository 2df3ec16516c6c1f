#include "mocks/firmware/grbl_firmware.h"

#include <cctype>
#include <cstdio>
#include <cstdlib>

namespace flarerig::sim {
namespace {

const char* kStateNames[] = {"Idle", "Run", "Hold", "Alarm", "Home"};

// Value of letter `axis` in a G-code line ("G0 X10.5 Y-3" -> 10.5), or false.
bool word(const std::string& line, char axis, double& out) {
  for (size_t i = 0; i < line.size(); ++i) {
    if (std::toupper(static_cast<unsigned char>(line[i])) != axis) continue;
    char* end = nullptr;
    const double v = std::strtod(line.c_str() + i + 1, &end);
    if (end == line.c_str() + i + 1) return false;
    out = v;
    return true;
  }
  return false;
}

}  // namespace

void GrblFirmware::banner() {
  m_.stop_here();
  spindle_on_ = false;
  spindle_ = 0;
  state_ = o_.homing_enabled ? State::Alarm : State::Idle;
  send("", false);
  send("Grbl 1.1h ['$' for help]", false);
  if (o_.homing_enabled) send("[MSG:'$H'|'$X' to unlock]", false);
}

void GrblFirmware::push_alarm(int code) {
  std::lock_guard lock(state_mutex());
  pending_alarm_ = code;
}

void GrblFirmware::reset_mid_move() {
  std::lock_guard lock(state_mutex());
  pending_reset_ = true;
}

int GrblFirmware::spindle() {
  std::lock_guard lock(state_mutex());
  return spindle_on_ ? spindle_ : 0;
}

std::string GrblFirmware::state_name() {
  std::lock_guard lock(state_mutex());
  return kStateNames[static_cast<int>(state_)];
}

void GrblFirmware::status_report() {
  char buf[160];
  std::snprintf(buf, sizeof buf, "<%s|MPos:%.3f,%.3f,0.000|FS:%.0f,%d|WCO:%.3f,%.3f,0.000>",
                kStateNames[static_cast<int>(state_)], m_.x, m_.y, m_.v * 60, spindle_on_ ? spindle_ : 0, o_.wco_x,
                o_.wco_y);
  send(buf, false);
}

void GrblFirmware::reply_settings() {
  char buf[64];
  send("$20=" + std::to_string(o_.soft_limits ? 1 : 0), false);
  send("$22=" + std::to_string(o_.homing_enabled ? 1 : 0), false);
  std::snprintf(buf, sizeof buf, "$110=%.3f", m_.max_speed * 60);
  send(buf, false);
  std::snprintf(buf, sizeof buf, "$130=%.3f", o_.max_travel_x);
  send(buf, false);
  std::snprintf(buf, sizeof buf, "$131=%.3f", o_.max_travel_y);
  send(buf, false);
  send("ok");
}

void GrblFirmware::on_realtime(char c) {
  if (!booted_) return;
  switch (c) {
    case '?':
      status_report();
      break;
    case '!':
      if (state_ == State::Run) {
        state_ = State::Hold;
        m_.v = 0;
      }
      break;
    case '~':
      if (state_ == State::Hold) state_ = m_.moving() ? State::Run : State::Idle;
      break;
    case 0x18:
      banner();
      break;
    default:
      break;
  }
}

void GrblFirmware::on_line(const std::string& raw) {
  std::string line;
  for (char ch : raw)
    if (!std::isspace(static_cast<unsigned char>(ch)))
      line += static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  if (line.empty()) {
    send("ok");
    return;
  }
  if (line == "$$") {
    reply_settings();
    return;
  }
  if (line == "$H") {
    if (!o_.homing_enabled) {
      send("error:5");
      return;
    }  // homing not enabled
    state_ = State::Home;
    homing_left_ = o_.homing_seconds;
    return;  // ok when homing is done
  }
  if (line == "$X") {
    if (state_ == State::Alarm) {
      state_ = State::Idle;
      send("[MSG:Caution: Unlocked]", false);
    }
    send("ok");
    return;
  }
  if (line[0] == '$') {
    send("error:3");
    return;
  }  // unsupported $ command
  if (state_ == State::Alarm) {
    send("error:9");
    return;
  }  // G-code locked out during alarm
  if (state_ == State::Home) {
    send("error:8");
    return;
  }
  if (line.rfind("M5", 0) == 0) {
    spindle_on_ = false;
    send("ok");
    return;
  }
  if (line.rfind("M3", 0) == 0) {
    double s = 0;
    if (word(line.substr(2), 'S', s)) spindle_ = static_cast<int>(s);
    spindle_on_ = true;
    send("ok");
    return;
  }
  if (line[0] == 'G') {
    // X/Y are work coordinates (G90); machine position = work + WCO.
    double wx = m_.tx - o_.wco_x, wy = m_.ty - o_.wco_y;
    word(line, 'X', wx);
    word(line, 'Y', wy);
    if (line.find("G0") == std::string::npos && line.find("G1") == std::string::npos) {
      send("ok");
      return;
    }  // G90, G21, ...
    const double tx = wx + o_.wco_x, ty = wy + o_.wco_y;
    if (o_.soft_limits && (tx < 0 || ty < 0 || tx > o_.max_travel_x || ty > o_.max_travel_y)) {
      send("ALARM:2", false);  // soft limit: GRBL stops and alarms
      send("[MSG:Reset to continue]", false);
      state_ = State::Alarm;
      send("ok");
      return;
    }
    m_.set_target(tx, ty);
    if (state_ == State::Idle) state_ = State::Run;
    send("ok");  // accepted, not arrived
    return;
  }
  send("error:20");  // unsupported or invalid g-code command
}

void GrblFirmware::on_tick(std::chrono::steady_clock::time_point now) {
  if (!booted_) {
    booted_ = true;
    last_ = now;
    banner();
    return;
  }
  const double dt = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  if (pending_reset_) {
    pending_reset_ = false;
    m_.x += 0.37;  // the position is lost: whatever the steppers did after the brown-out
    banner();
    return;
  }
  if (pending_alarm_) {
    send("ALARM:" + std::to_string(pending_alarm_), false);
    pending_alarm_ = 0;
    m_.stop_here();
    state_ = State::Alarm;
  }
  if (state_ == State::Home) {
    homing_left_ -= dt;
    if (homing_left_ <= 0) {
      m_.x = m_.y = m_.tx = m_.ty = 0;
      state_ = State::Idle;
      send("ok");
    }
  }
  if (state_ == State::Run) {
    m_.advance(dt);
    if (!m_.moving()) state_ = State::Idle;
  }
}

}  // namespace flarerig::sim
