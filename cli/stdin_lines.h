// Lines typed or piped on stdin for a poll() loop that also waits on a socket.
#pragma once
#include <cerrno>
#include <optional>
#include <string>

#include <unistd.h>

namespace flarerig::cli {

// Lines typed or piped on stdin, read with read(2): poll() then tells exactly whether unread input is
// left (std::cin would keep piped lines in its own buffer, where poll cannot see them).
class StdinLines {
 public:
  std::optional<std::string> take() {
    const auto nl = buffer_.find('\n');
    if (nl == std::string::npos && !(eof_ && !buffer_.empty())) return std::nullopt;
    std::string line = buffer_.substr(0, nl);
    buffer_.erase(0, nl == std::string::npos ? buffer_.size() : nl + 1);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  }
  bool exhausted() const { return eof_ && buffer_.empty(); }
  void fill() {
    char buf[4096];
    const ssize_t n = ::read(STDIN_FILENO, buf, sizeof buf);
    if (n < 0 && errno == EINTR) return;
    if (n <= 0)
      eof_ = true;
    else
      buffer_.append(buf, static_cast<size_t>(n));
  }

 private:
  std::string buffer_;
  bool eof_ = false;
};

}  // namespace flarerig::cli
