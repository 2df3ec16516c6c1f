#include "drivers/plate/psfp_plate.h"

#include <cmath>

#include <fmt/format.h>

#include "drivers/plate/psfp_replies.h"

namespace flarerig {
namespace {

ErrorCode code_for_err(int err) {
  switch (err) {
    case 2:
    case 3:
      return ErrorCode::BadInput;
    case 4:
    case 5:
      return ErrorCode::Alarm;
    case 6:
      return ErrorCode::Busy;
    default:
      return ErrorCode::Protocol;
  }
}

}  // namespace

Result<std::string> PsfpPlate::request(const std::string& line, std::chrono::milliseconds timeout, bool interruptible) {
  if (!link_) return fail(ErrorCode::Disconnected, "PSFP plate on " + path_ + " is not open");
  if (auto s = link_->write(line + "\n"); !s) return std::unexpected(s.error());
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0)
      return fail(ErrorCode::Timeout, fmt::format("the plate did not answer '{}' within {} ms", line, timeout.count()),
                  true);
    if (interruptible && interrupted()) {
      if (auto s = stop_after_interrupt(line); !s) return std::unexpected(s.error());
      return fail(ErrorCode::Interrupted, "'" + line + "' was interrupted: the plate stopped");
    }
    auto reply = link_->read_line(interruptible ? std::min(left, std::chrono::milliseconds(20)) : left);
    if (!reply) {
      if (reply.error().code == ErrorCode::Timeout) continue;
      return std::unexpected(reply.error());
    }
    const PsfpLine l = classify_psfp_line(*reply);
    if (l.kind == PsfpLineKind::Reset)
      return fail(ErrorCode::Protocol,
                  "the plate restarted (" + *reply + ") while waiting for '" + line + "': home it again");
    if (l.kind == PsfpLineKind::Error)
      return fail(code_for_err(l.err), fmt::format("the plate refused '{}': {}", line, l.text), l.err == 6);
    if (l.kind == PsfpLineKind::Reply) return *reply;
    // EVT lines and line noise (a garbled byte burst): skip them and keep waiting for the reply.
  }
}

Status PsfpPlate::open() {
  if (link_) return {};
  auto link = open_serial_link(path_, o_.baud);
  if (!link) return std::unexpected(link.error());
  link_ = std::move(*link);
  auto id = request("ID?", o_.reply_timeout);
  if (!id) {
    close();
    return std::unexpected(id.error());
  }
  const auto ident = parse_psfp_id(*id);
  if (!ident) {
    close();
    return fail(ErrorCode::Protocol, "not a PSFP plate on " + path_ + " (ID? answered '" + *id + "')");
  }
  if (ident->version != 1) {
    close();
    return fail(ErrorCode::Unsupported,
                fmt::format("PSFP version {} on {}; this flarerig speaks version 1", ident->version, path_));
  }
  info_ = PlateInfo{ident->model, ident->serial, ident->cols, ident->rows, ident->pitch_mm, true};
  return {};
}

void PsfpPlate::close() {
  if (link_) link_->close();
  link_.reset();
}

Result<PlateInfo> PsfpPlate::info() {
  if (!link_) return fail(ErrorCode::Disconnected, "PSFP plate on " + path_ + " is not open");
  return info_;
}

// STOP ends the pending MOVE / HOME with `ERR 7 stopped` and is itself answered `OK`.
Status PsfpPlate::stop_after_interrupt(const std::string& line) {
  if (auto s = link_->write("STOP\n"); !s) return s;
  // A move that arrived just before STOP was answered OK already: then two OKs come, else ERR 7 + OK.
  int oks_wanted = 0;
  const auto deadline = std::chrono::steady_clock::now() + o_.reply_timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto reply = link_->read_line(o_.reply_timeout);
    if (!reply) {
      if (reply.error().code == ErrorCode::Timeout) continue;
      return std::unexpected(reply.error());
    }
    if (reply->rfind("ERR 7", 0) == 0) {
      oks_wanted = 1;
      continue;
    }
    if (reply->rfind("OK", 0) == 0) {
      if (oks_wanted == 0) {
        oks_wanted = 1;
        continue;
      }  // the move's own OK
      return {};
    }
  }
  return fail(ErrorCode::Timeout, "the plate did not confirm STOP after interrupting '" + line + "'", true);
}

Status PsfpPlate::home() {
  auto r = request("HOME", o_.move_timeout, true);
  if (!r) return std::unexpected(r.error());
  return {};
}

Status PsfpPlate::move_to(double x, double y) {
  auto r = request(fmt::format("MOVE {:.3f} {:.3f}", x, y), o_.move_timeout, true);  // OK only once arrived
  if (!r) return std::unexpected(r.error());
  auto p = position();
  if (!p) return std::unexpected(p.error());
  if (std::hypot(p->x_mm - x, p->y_mm - y) > 0.01)
    return fail(ErrorCode::Protocol, fmt::format("the plate said OK but reports ({:.3f}, {:.3f}), not ({:.3f}, {:.3f})",
                                                 p->x_mm, p->y_mm, x, y));
  return {};
}

Result<PlatePosition> PsfpPlate::position() {
  auto r = request("POS?", o_.reply_timeout);
  if (!r) return std::unexpected(r.error());
  auto p = parse_psfp_position(*r);
  if (!p) return fail(ErrorCode::Protocol, "unreadable position: " + *r);
  return *p;
}

Status PsfpPlate::set_source(int index, double level) {
  if (!(level >= 0 && level <= 1)) return fail(ErrorCode::BadInput, "source level must be 0..1");
  const int count = info_.led_columns * info_.led_rows;
  if (index >= count)
    return fail(ErrorCode::BadInput,
                fmt::format("LED {} does not exist (the plate has {} x {})", index, info_.led_columns, info_.led_rows));
  const int dn = static_cast<int>(std::lround(level * 4095));
  const std::string cmd = index < 0 ? (dn == 0 ? std::string("LED OFF") : fmt::format("LED ALL {}", dn))
                                    : fmt::format("LED {} {}", index, dn);
  auto r = request(cmd, o_.reply_timeout);
  if (!r) return std::unexpected(r.error());
  return {};
}

Status PsfpPlate::stop() {
  auto r = request("STOP", o_.reply_timeout);  // stops the stage and switches every LED off
  if (!r) return std::unexpected(r.error());
  return {};
}

}  // namespace flarerig
