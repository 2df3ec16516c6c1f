// PortLock: one user per serial port. The truth is flock(LOCK_EX) on the open port, which the kernel
// releases the moment its holder dies. The UUCP-style lock file LCK..NAME (in $FLARERIG_LOCK_DIR, else
// /run/lock, else /var/lock) holding the holder's PID is information only: it names who has the port when
// the flock refuses us ("in use by PID N (command)"), and whatever PID it names — a dead one, a zombie
// not yet reaped after a SIGKILL, any other process — never refuses a port whose flock we got.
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
