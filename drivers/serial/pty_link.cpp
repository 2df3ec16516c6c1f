#include "drivers/serial/pty_link.h"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

namespace flarerig {
namespace {

speed_t to_speed(int baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 230400:
      return B230400;
    default:
      return B115200;
  }
}

}  // namespace

bool is_pseudo_terminal(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISCHR(st.st_mode)) return false;
  const unsigned m = major(st.st_rdev);
  return m >= 136 && m <= 143;  // Unix98 pty slaves (Documentation/admin-guide/devices.txt)
}

Result<std::unique_ptr<PtyLink>> PtyLink::open(const std::string& path, int baud) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    const int e = errno;
    return fail(e == ENOENT  ? ErrorCode::NotFound
                : e == EBUSY ? ErrorCode::Claimed
                             : ErrorCode::Io,
                "open " + path + ": " + std::strerror(e));
  }
  auto lock = PortLock::acquire(fd, path);  // before touching its settings: they may be another user's
  if (!lock) {
    ::close(fd);
    return std::unexpected(lock.error());
  }
  termios t{};
  if (::tcgetattr(fd, &t) != 0) {
    const int e = errno;
    ::close(fd);
    return fail(ErrorCode::BadInput, path + " is not a terminal: " + std::strerror(e));
  }
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS);
  ::cfsetispeed(&t, to_speed(baud));
  ::cfsetospeed(&t, to_speed(baud));
  if (::tcsetattr(fd, TCSANOW, &t) != 0) {
    const int e = errno;
    ::close(fd);
    return fail(ErrorCode::Io, "configure " + path + ": " + std::strerror(e));
  }
  ::tcflush(fd, TCIOFLUSH);  // whatever a previous session left in the buffers is not for us
  return std::unique_ptr<PtyLink>(new PtyLink(path, fd, std::move(*lock)));
}

PtyLink::~PtyLink() { close(); }

void PtyLink::close() {
  lock_.release();
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

Status PtyLink::write(std::string_view bytes) {
  if (fd_ < 0) return fail(ErrorCode::Disconnected, path_ + " is closed");
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      pollfd p{fd_, POLLOUT, 0};
      ::poll(&p, 1, 100);
      continue;
    }
    return fail(ErrorCode::Disconnected, "write " + path_ + ": " + std::strerror(errno), true);
  }
  return {};
}

Result<std::string> PtyLink::read_line(std::chrono::milliseconds timeout) {
  if (fd_ < 0) return fail(ErrorCode::Disconnected, path_ + " is closed");
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (auto line = lines_.take_line()) return *line;
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0)
      return fail(ErrorCode::Timeout, "no reply on " + path_ + " within " + std::to_string(timeout.count()) + " ms",
                  true);
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left.count()));
    if (r < 0 && errno != EINTR) return fail(ErrorCode::Io, "poll " + path_ + ": " + std::strerror(errno));
    if (r <= 0) continue;
    if (p.revents & (POLLHUP | POLLERR)) {
      char buf[256];
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n > 0) {
        lines_.append(buf, static_cast<size_t>(n));
        continue;
      }
      return fail(ErrorCode::Disconnected, "the other end of " + path_ + " hung up", true);
    }
    char buf[256];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n > 0)
      lines_.append(buf, static_cast<size_t>(n));
    else if (n == 0)
      return fail(ErrorCode::Disconnected, "the other end of " + path_ + " hung up", true);
  }
}

}  // namespace flarerig
