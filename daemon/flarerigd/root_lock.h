// RootLock: one flarerigd per dataset root. Two daemons on one root contradict each other (each has its
// own engine over one catalogue and one tree of files), so the second is refused before it reads
// anything: flock(LOCK_EX | LOCK_NB) on ROOT/.flarerigd.lock, held for the daemon's life and dropped by
// the kernel when it dies (a SIGKILL leaves nothing to clean up). The file holds the holder's PID, as
// information for the refusal only; the flock decides.
#pragma once
#include <filesystem>

#include "drivers/core/error.h"

namespace flarerig {

class RootLock {
 public:
  // Claimed ("... in use by flarerigd PID N ...") when another process holds the root.
  static Result<RootLock> acquire(const std::filesystem::path& root);
  RootLock() = default;
  RootLock(RootLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  RootLock& operator=(RootLock&& o) noexcept;
  ~RootLock();
  static std::filesystem::path file_for(const std::filesystem::path& root) { return root / ".flarerigd.lock"; }

 private:
  explicit RootLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace flarerig
