// Built when WITH_SERIALPORT=OFF: only pseudo-terminals and plain termios devices.
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include "drivers/serial/pty_link.h"

namespace flarerig {

bool is_pseudo_terminal(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0 || !S_ISCHR(st.st_mode)) return false;
  const unsigned m = major(st.st_rdev);
  return m >= 136 && m <= 143;
}

Result<std::unique_ptr<SerialLink>> open_serial_link(const std::string& path, int baud) {
  auto p = PtyLink::open(path, baud);
  if (!p) return std::unexpected(p.error());
  return std::unique_ptr<SerialLink>(std::move(*p));
}

}  // namespace flarerig
