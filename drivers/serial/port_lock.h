// PortLock: one user per serial port, as serial tools do it. flock(LOCK_EX) on the open port (released by
// the kernel if the holder dies) and a UUCP-style lock file LCK..NAME holding the holder's PID (in
// $FLARERIG_LOCK_DIR, else /run/lock, else /var/lock), which names who has it: a second user is refused
// with "in use by PID N (command)". A lock file whose PID is gone is stale and replaced; a live PID in it
// (another tool that uses lock files only, e.g. minicom) refuses us too.
#pragma once
#include <string>

#include "drivers/core/error.h"

namespace flarerig {

class PortLock {
 public:
  // Locks the port open on `fd` (named `path`); Claimed with the holder's PID when someone has it.
  static Result<PortLock> acquire(int fd, const std::string& path);
  PortLock() = default;
  PortLock(PortLock&& o) noexcept : lock_file_(std::move(o.lock_file_)) { o.lock_file_.clear(); }
  PortLock& operator=(PortLock&& o) noexcept;
  ~PortLock() { release(); }
  // Removes the lock file (the flock goes with the port's fd when it is closed).
  void release();
  // The lock file's path for a port (for messages and tests).
  static std::string lock_file_for(const std::string& path);

 private:
  explicit PortLock(std::string lock_file) : lock_file_(std::move(lock_file)) {}
  std::string lock_file_;
};

}  // namespace flarerig
