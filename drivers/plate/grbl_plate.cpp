#include "drivers/plate/grbl_plate.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include <fmt/format.h>

#include "drivers/plate/grbl_codes.h"
#include "drivers/plate/grbl_replies.h"

namespace flarerig {
namespace {

constexpr size_t kRxBuffer = 127;  // GRBL's 128-byte serial receive buffer, minus one

}  // namespace

Status GrblPlate::require_open() const {
  if (!link_) return fail(ErrorCode::Disconnected, "GRBL plate on " + path_ + " is not open");
  return {};
}

Status GrblPlate::on_pushed(const std::string& line) {
  if (auto alarm = parse_grbl_alarm(line)) {
    last_alarm_ = *alarm;
    state_ = "Alarm";
    return fail(ErrorCode::Alarm, fmt::format("GRBL ALARM:{}: {}", last_alarm_, grbl_alarm_text(last_alarm_)));
  }
  if (auto banner = parse_grbl_banner(line)) {
    reset_seen_ = true;
    version_ = *banner;
    in_flight_.clear();
    return fail(ErrorCode::Protocol, "the GRBL controller reset (" + line + "): position is lost, home again");
  }
  if (auto report = parse_grbl_status(line)) {
    state_ = report->state;
    if (report->mpos) {
      mpos_x_ = report->mpos->x;
      mpos_y_ = report->mpos->y;
      if (report->wco) {
        wco_x_ = report->wco->x;
        wco_y_ = report->wco->y;
      }
    }
    return {};
  }
  return {};  // [MSG:...], [GC:...], settings echo, garbage from a noisy line or a garbled report: nothing to act on
}

Status GrblPlate::wait_for_banner() {
  const auto deadline = std::chrono::steady_clock::now() + o_.banner_timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto line = link_->read_line(std::chrono::milliseconds(100));
    if (!line) {
      if (line.error().code == ErrorCode::Timeout) continue;
      return std::unexpected(line.error());
    }
    if (auto banner = parse_grbl_banner(*line)) {
      version_ = *banner;
      in_flight_.clear();
      return {};
    }
  }
  return fail(ErrorCode::Timeout,
              "no GRBL banner on " + path_ + " within " + std::to_string(o_.banner_timeout.count()) +
                  " ms after a reset (wrong port or baud rate, or not a GRBL board?)",
              true);
}

Status GrblPlate::open() {
  if (link_) return {};
  auto link = open_serial_link(path_, o_.baud);
  if (!link) return std::unexpected(link.error());
  link_ = std::move(*link);
  // Opening a real port resets the board (DTR); a pty does not. A soft reset gives every case a banner.
  if (auto s = link_->write(std::string(1, '\x18')); !s) {
    close();
    return s;
  }
  if (auto s = wait_for_banner(); !s) {
    close();
    return s;
  }
  reset_seen_ = false;
  // Settings: homing ($22), travel ($130/$131), max rate ($110).
  if (auto s = link_->write("$$\n"); !s) {
    close();
    return s;
  }
  const auto deadline = std::chrono::steady_clock::now() + o_.reply_timeout;
  for (;;) {
    auto line = link_->read_line(
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
    if (!line) {
      close();
      return fail(ErrorCode::Timeout, "GRBL did not list its settings ($$) on " + path_, true);
    }
    if (*line == "ok") break;
    if (auto code = parse_grbl_error(*line)) {
      close();
      return fail(ErrorCode::Protocol, "GRBL refused $$: " + grbl_error_text(*code));
    }
    if (auto setting = parse_grbl_setting(*line)) {
      if (setting->key == 22) homing_enabled_ = setting->value != 0;
      if (setting->key == 110) max_rate_mm_min_ = setting->value;
      if (setting->key == 130) max_x_ = setting->value;
      if (setting->key == 131) max_y_ = setting->value;
    }
  }
  return refresh_status();
}

void GrblPlate::close() {
  if (link_) link_->close();
  link_.reset();
}

Status GrblPlate::command(const std::string& line, std::chrono::milliseconds timeout) {
  if (auto s = require_open(); !s) return s;
  const size_t len = line.size() + 1;
  if (len > kRxBuffer) return fail(ErrorCode::BadInput, "line longer than GRBL's receive buffer: " + line);
  // Character counting: never more unacknowledged bytes in flight than GRBL can buffer.
  size_t used = 0;
  for (size_t n : in_flight_) used += n;
  if (used + len > kRxBuffer) return fail(ErrorCode::Busy, "GRBL receive buffer full", true);
  if (auto s = link_->write(line + "\n"); !s) return s;
  in_flight_.push_back(len);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      in_flight_.clear();  // unknown state: the next reset or banner resynchronises
      return fail(ErrorCode::Timeout, fmt::format("GRBL did not answer '{}' within {} ms", line, timeout.count()),
                  true);
    }
    auto reply = link_->read_line(left);
    if (!reply) {
      if (reply.error().code == ErrorCode::Timeout) continue;
      return std::unexpected(reply.error());
    }
    if (*reply == "ok") {
      in_flight_.pop_front();
      return {};
    }
    if (auto error = parse_grbl_error(*reply)) {
      in_flight_.pop_front();
      const int code = *error;
      return fail(code == 9 ? ErrorCode::Alarm : ErrorCode::Protocol,
                  fmt::format("GRBL error:{} on '{}': {}", code, line, grbl_error_text(code)));
    }
    if (auto s = on_pushed(*reply); !s) return s;
  }
}

Status GrblPlate::refresh_status() {
  if (auto s = require_open(); !s) return s;
  if (auto s = link_->write("?"); !s) return s;  // real-time byte: no newline, no ok
  const auto deadline = std::chrono::steady_clock::now() + o_.reply_timeout;
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return fail(ErrorCode::Timeout, "GRBL sent no status report on " + path_, true);
    auto line = link_->read_line(left);
    if (!line) {
      if (line.error().code == ErrorCode::Timeout) continue;
      return std::unexpected(line.error());
    }
    if (!line->empty() && line->front() == '<') return on_pushed(*line);  // the report (one garbled is skipped)
    if (auto s = on_pushed(*line); !s) return s;
  }
}

Result<PlateInfo> GrblPlate::info() {
  if (auto s = require_open(); !s) return std::unexpected(s.error());
  return PlateInfo{version_, path_, 1, 1, 0.0, true};
}

Status GrblPlate::home() {
  if (auto s = require_open(); !s) return s;
  reset_seen_ = false;
  if (homing_enabled_) {
    if (auto s = command("$H", o_.homing_timeout); !s) return s;
  } else {
    // No homing switches: unlock and take the current position as it is.
    if (auto s = command("$X", o_.reply_timeout); !s) return s;
  }
  last_alarm_ = 0;
  return refresh_status();
}

Status GrblPlate::move_to(double x, double y) {
  if (auto s = refresh_status(); !s) return s;
  if (state_ == "Alarm")
    return fail(ErrorCode::Alarm,
                last_alarm_ ? fmt::format("the stage is in Alarm ({}): home it first", grbl_alarm_text(last_alarm_))
                            : std::string("the stage is in Alarm (not homed since power-on): home it first"));
  if ((max_x_ > 0 && std::abs(x) > max_x_) || (max_y_ > 0 && std::abs(y) > max_y_))
    return fail(
        ErrorCode::BadInput,
        fmt::format("({:g}, {:g}) mm is outside the stage travel ({:g} x {:g} mm, $130/$131)", x, y, max_x_, max_y_));
  reset_seen_ = false;
  if (auto s = command(fmt::format("G90 G0 X{:.3f} Y{:.3f}", x, y), o_.reply_timeout); !s) return s;
  const double distance = std::hypot(x - (mpos_x_ - wco_x_), y - (mpos_y_ - wco_y_));
  // Three times the move at the rated speed, plus 5 s; capped at an hour (a stage reporting an absurd
  // position must not make the wait undefined or endless).
  const double move_ms = std::min(3000.0 * 60.0 * distance / std::max(1.0, max_rate_mm_min_), 3.6e6);
  const auto limit = std::chrono::steady_clock::now() + o_.reply_timeout +
                     std::chrono::milliseconds(static_cast<long>(std::isfinite(move_ms) ? move_ms : 3.6e6) + 5000);
  while (std::chrono::steady_clock::now() < limit) {
    std::this_thread::sleep_for(o_.poll_interval);
    if (interrupted()) {
      if (auto s = stop(); !s) return s;  // feed hold + soft reset: the planner is empty, the stage still
      return fail(ErrorCode::Interrupted,
                  fmt::format("the move to ({:g}, {:g}) was interrupted: the stage stopped", x, y));
    }
    if (auto s = refresh_status(); !s) return s;
    if (state_ == "Alarm")
      return fail(ErrorCode::Alarm,
                  fmt::format("the stage went into Alarm during the move ({})", grbl_alarm_text(last_alarm_)));
    const double wx = mpos_x_ - wco_x_, wy = mpos_y_ - wco_y_;
    if (state_ == "Idle") {
      if (std::hypot(wx - x, wy - y) <= o_.tolerance_mm) return {};
      return fail(ErrorCode::Protocol,
                  fmt::format("GRBL is idle at ({:.3f}, {:.3f}), not at the target ({:.3f}, {:.3f})", wx, wy, x, y));
    }
  }
  return fail(ErrorCode::Timeout,
              fmt::format("the stage did not arrive at ({:g}, {:g}) in time (state {})", x, y, state_), true);
}

Result<PlatePosition> GrblPlate::position() {
  if (auto s = refresh_status(); !s) return std::unexpected(s.error());
  return PlatePosition{mpos_x_ - wco_x_, mpos_y_ - wco_y_};
}

Status GrblPlate::set_source(int index, double level) {
  if (index > 0) return fail(ErrorCode::BadInput, "a GRBL plate has one source (index 0 or all)");
  if (!(level >= 0 && level <= 1)) return fail(ErrorCode::BadInput, "source level must be 0..1");
  if (level == 0) return command("M5", o_.reply_timeout);
  return command(fmt::format("M3 S{}", static_cast<int>(std::lround(level * 1000))), o_.reply_timeout);
}

Status GrblPlate::stop() {
  if (auto s = require_open(); !s) return s;
  if (auto s = link_->write("!"); !s) return s;  // feed hold: decelerate
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  if (auto s = link_->write(std::string(1, '\x18')); !s) return s;  // soft reset: flush the planner
  if (auto s = wait_for_banner(); !s) return s;
  return refresh_status();
}

}  // namespace flarerig
