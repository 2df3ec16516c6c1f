#include "mocks/firmware/psfp_firmware.h"

#include <cstdio>
#include <sstream>

namespace flarerig::sim {

std::vector<int> PsfpFirmware::leds() {
  std::lock_guard lock(state_mutex());
  return leds_;
}

std::pair<double, double> PsfpFirmware::stage() {
  std::lock_guard lock(state_mutex());
  return {m_.x, m_.y};
}

void PsfpFirmware::fault_motion(int code) {
  std::lock_guard lock(state_mutex());
  pending_fault_ = code;
}

void PsfpFirmware::push_event(const std::string& text) {
  std::lock_guard lock(state_mutex());
  pending_events_.push_back(text);
}

void PsfpFirmware::reset_mid_move() {
  std::lock_guard lock(state_mutex());
  pending_reset_ = true;
}

void PsfpFirmware::on_line(const std::string& line) {
  std::istringstream in(line);
  std::string cmd;
  in >> cmd;
  char buf[160];
  if (cmd.empty()) return;
  if (cmd == "ID?") {
    std::snprintf(buf, sizeof buf, "PSFP 1 %s %s %dx%d %.3f", o_.model.c_str(), o_.serial.c_str(), o_.cols, o_.rows,
                  o_.pitch_mm);
    send(buf);
  } else if (cmd == "POS?") {
    std::snprintf(buf, sizeof buf, "POS %.3f %.3f", m_.x, m_.y);
    send(buf);
  } else if (cmd == "STAT?") {
    send(std::string("STAT ") +
         (fault_               ? "FAULT "
          : moving_ || homing_ ? "MOVING "
                               : "IDLE ") +
         std::to_string(fault_));
  } else if (cmd == "STOP") {
    if (moving_ || homing_) send("ERR 7 stopped");  // the pending MOVE / HOME ends here
    moving_ = homing_ = false;
    m_.stop_here();
    std::fill(leds_.begin(), leds_.end(), 0);
    send("OK");
  } else if (moving_ || homing_) {
    send("ERR 6 busy: a move is in progress");
  } else if (cmd == "HOME") {
    if (!o_.has_stage) {
      homed_ = true;
      send("OK");
      return;
    }
    fault_ = 0;
    homing_ = true;
    m_.set_target(0, 0);
  } else if (cmd == "MOVE") {
    double x = 0, y = 0;
    if (!(in >> x >> y)) {
      send("ERR 2 MOVE wants two numbers: MOVE <x_mm> <y_mm>");
      return;
    }
    if (!o_.has_stage) {
      send("ERR 1 this plate has no stage");
      return;
    }
    if (o_.needs_home && !homed_) {
      send("ERR 4 not homed: send HOME first");
      return;
    }
    if (x < 0 || y < 0 || x > o_.travel_x || y > o_.travel_y) {
      std::snprintf(buf, sizeof buf, "ERR 3 target outside travel 0..%.0f x 0..%.0f mm", o_.travel_x, o_.travel_y);
      send(buf);
      return;
    }
    if (fault_) {
      send("ERR 5 motion fault " + std::to_string(fault_) + ": HOME to clear");
      return;
    }
    m_.set_target(x, y);
    moving_ = true;  // OK when arrived
  } else if (cmd == "LED") {
    std::string which;
    int level = -1;
    in >> which;
    if (which == "OFF") {
      std::fill(leds_.begin(), leds_.end(), 0);
      send("OK");
      return;
    }
    if (!(in >> level) || level < 0 || level > 4095) {
      send("ERR 2 LED wants a level 0..4095");
      return;
    }
    if (which == "ALL") {
      std::fill(leds_.begin(), leds_.end(), level);
      send("OK");
      return;
    }
    char* end = nullptr;
    const long idx = std::strtol(which.c_str(), &end, 10);
    if (end == which.c_str() || *end) {
      send("ERR 2 LED wants an index, ALL or OFF");
      return;
    }
    if (idx < 0 || idx >= static_cast<long>(leds_.size())) {
      send("ERR 3 LED index outside 0.." + std::to_string(leds_.size() - 1));
      return;
    }
    leds_[static_cast<size_t>(idx)] = level;
    send("OK");
  } else {
    send("ERR 1 unknown command '" + cmd + "'");
  }
}

void PsfpFirmware::on_tick(std::chrono::steady_clock::time_point now) {
  if (last_.time_since_epoch().count() == 0) last_ = now;
  const double dt = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  for (const auto& e : pending_events_) send("EVT " + e, false);
  pending_events_.clear();
  if (pending_reset_) {
    pending_reset_ = false;
    moving_ = homing_ = homed_ = false;
    m_.stop_here();
    send("EVT RESET power-on", false);
    return;
  }
  if ((moving_ || homing_) && pending_fault_) {
    fault_ = pending_fault_;
    pending_fault_ = 0;
    m_.stop_here();
    const bool was_home = homing_;
    moving_ = homing_ = false;
    send("ERR 5 motion fault " + std::to_string(fault_) + (was_home ? " while homing" : " (stall)"));
    return;
  }
  if (moving_ || homing_) {
    m_.advance(dt);
    if (!m_.moving()) {
      if (homing_) homed_ = true;
      moving_ = homing_ = false;
      send("OK");
    }
  }
}

}  // namespace flarerig::sim
