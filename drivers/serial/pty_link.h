// PtyLink: a termios serial link; used for pseudo-terminals (the firmware simulators) and as a fallback.
#pragma once
#include "drivers/serial/line_buffer.h"
#include "drivers/serial/port_lock.h"
#include "drivers/serial_link.h"

namespace flarerig {

class PtyLink final : public SerialLink {
 public:
  static Result<std::unique_ptr<PtyLink>> open(const std::string& path, int baud);
  ~PtyLink() override;
  Status write(std::string_view bytes) override;
  Result<std::string> read_line(std::chrono::milliseconds timeout) override;
  void close() override;
  const std::string& path() const override { return path_; }

 private:
  PtyLink(std::string path, int fd, PortLock lock) : path_(std::move(path)), fd_(fd), lock_(std::move(lock)) {}
  std::string path_;
  int fd_ = -1;
  PortLock lock_;  // one user per port
  LineBuffer lines_;
};

}  // namespace flarerig
