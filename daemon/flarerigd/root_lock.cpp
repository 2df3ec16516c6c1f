#include "daemon/flarerigd/root_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace flarerig {

Result<RootLock> RootLock::acquire(const std::filesystem::path& root) {
  std::error_code ec;
  std::filesystem::create_directories(root, ec);  // a new root; opening the catalogue reports what fails
  const auto file = file_for(root);
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0)
    return fail(ErrorCode::Io,
                "cannot open " + file.string() + " (the lock that keeps one daemon per root): " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    std::string who = "another process";
    char text[32] = {};
    if (const ssize_t n = ::pread(fd, text, sizeof text - 1, 0); n > 0) {
      const long pid = std::strtol(text, nullptr, 10);
      if (pid > 0) who = "flarerigd PID " + std::to_string(pid);
    }
    ::close(fd);
    if (err != EWOULDBLOCK) return fail(ErrorCode::Io, "lock " + file.string() + ": " + std::strerror(err));
    return fail(ErrorCode::Claimed, "dataset root " + root.string() + " is in use by " + who +
                                        ": one daemon per root (stop that one, or talk to it through its socket)");
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    // The PID is information only: the flock is held all the same.
  }
  return RootLock(fd);
}

RootLock& RootLock::operator=(RootLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

RootLock::~RootLock() {
  if (fd_ >= 0) ::close(fd_);  // the PID stays in the file; the next holder overwrites it
}

}  // namespace flarerig
