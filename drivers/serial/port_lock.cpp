#include "drivers/serial/port_lock.h"

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

namespace flarerig {
namespace {

std::string lock_dir() {
  if (const char* d = std::getenv("FLARERIG_LOCK_DIR"); d && *d) return d;
  for (const char* d : {"/run/lock", "/var/lock"})
    if (::access(d, W_OK | X_OK) == 0) return d;
  return {};
}

// The PID a lock file names (ASCII, as UUCP / lockdev write it), if it is a live process.
std::optional<pid_t> live_holder(const std::string& file) {
  std::ifstream in(file);
  long pid = 0;
  if (!(in >> pid) || pid <= 0) return std::nullopt;
  if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) return std::nullopt;
  return static_cast<pid_t>(pid);
}

std::string command_of(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/comm");
  std::string comm;
  std::getline(in, comm);
  return comm.empty() ? std::string() : " (" + comm + ")";
}

Error in_use(const std::string& path, std::optional<pid_t> pid) {
  if (!pid)
    return {ErrorCode::Claimed, "serial port " + path + " is in use by another process (it holds the port's lock)",
            false};
  return {ErrorCode::Claimed,
          "serial port " + path + " is in use by PID " + std::to_string(*pid) + command_of(*pid) +
              ": one plate command at a time (stop it, or talk to the plate through the program that has it)",
          false};
}

}  // namespace

std::string PortLock::lock_file_for(const std::string& path) {
  const std::string dir = lock_dir();
  if (dir.empty()) return {};
  std::string name = path.rfind("/dev/", 0) == 0 ? path.substr(5) : path;
  for (char& c : name)
    if (c == '/') c = '_';
  return dir + "/LCK.." + name;
}

Result<PortLock> PortLock::acquire(int fd, const std::string& path) {
  const std::string file = lock_file_for(path);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EWOULDBLOCK) return std::unexpected(in_use(path, file.empty() ? std::nullopt : live_holder(file)));
    return fail(ErrorCode::Io, "lock " + path + ": " + std::strerror(errno));
  }
  if (file.empty()) return PortLock();  // no writable lock directory: the flock alone guards the port
  // We hold the flock: whoever the lock file names (a SIGKILLed daemon's zombie, a reused PID) does not.
  // Written next to it and renamed: a reader never sees a half-written PID.
  const std::string tmp = file + "." + std::to_string(::getpid());
  const int lf = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (lf < 0) return PortLock();  // a lock directory we may not write: the flock still holds
  char text[16];
  const int n = std::snprintf(text, sizeof text, "%10d\n", static_cast<int>(::getpid()));
  const bool ok = ::write(lf, text, static_cast<size_t>(n)) == n;
  ::close(lf);
  if (!ok || ::rename(tmp.c_str(), file.c_str()) != 0) {
    ::unlink(tmp.c_str());
    return PortLock();
  }
  return PortLock(file);
}

PortLock& PortLock::operator=(PortLock&& o) noexcept {
  if (this != &o) {
    release();
    lock_file_ = std::move(o.lock_file_);
    o.lock_file_.clear();
  }
  return *this;
}

void PortLock::release() {
  if (lock_file_.empty()) return;
  if (auto holder = live_holder(lock_file_); holder && *holder == ::getpid()) ::unlink(lock_file_.c_str());
  lock_file_.clear();
}

}  // namespace flarerig
