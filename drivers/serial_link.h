// A byte link to plate firmware: real serial ports (libserialport) or pseudo-terminals (termios).
#pragma once
#include <chrono>
#include <memory>
#include <string>
#include <string_view>

#include "drivers/core/error.h"

namespace flarerig {

class SerialLink {
 public:
  virtual ~SerialLink() = default;
  virtual Status write(std::string_view bytes) = 0;
  // One line without its "\n" / "\r\n"; Timeout (retryable) if none arrives in time.
  virtual Result<std::string> read_line(std::chrono::milliseconds timeout) = 0;
  virtual void close() = 0;  // idempotent
  virtual const std::string& path() const = 0;
};

// Picks PtyLink for pseudo-terminals (libserialport refuses them) and LibSerialPortLink otherwise.
// 8N1, no flow control.
Result<std::unique_ptr<SerialLink>> open_serial_link(const std::string& path, int baud);

bool is_pseudo_terminal(const std::string& path);

}  // namespace flarerig
