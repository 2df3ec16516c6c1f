// Built when WITH_SERIALPORT=OFF: only pseudo-terminals and plain termios devices.
#include "drivers/serial/pty_link.h"

namespace flarerig {

Result<std::unique_ptr<SerialLink>> open_serial_link(const std::string& path, int baud) {
  auto p = PtyLink::open(path, baud);
  if (!p) return std::unexpected(p.error());
  return std::unique_ptr<SerialLink>(std::move(*p));
}

}  // namespace flarerig
