// LibSerialPortLink: real serial ports (USB-serial GRBL boards, plate firmware) through libserialport.
#pragma once
#include <vector>

#include "drivers/serial/line_buffer.h"
#include "drivers/serial/port_lock.h"
#include "drivers/serial_link.h"

struct sp_port;

namespace flarerig {

struct SerialPortInfo {
  std::string path;
  std::string description;
  int usb_vid = -1, usb_pid = -1;  // -1 when not a USB adapter
};

// Ports libserialport lists right now (pseudo-terminals are never listed).
Result<std::vector<SerialPortInfo>> list_serial_ports();

class LibSerialPortLink final : public SerialLink {
 public:
  static Result<std::unique_ptr<LibSerialPortLink>> open(const std::string& path, int baud);
  ~LibSerialPortLink() override;
  Status write(std::string_view bytes) override;
  Result<std::string> read_line(std::chrono::milliseconds timeout) override;
  void close() override;
  const std::string& path() const override { return path_; }

 private:
  LibSerialPortLink(std::string path, sp_port* port, PortLock lock)
      : path_(std::move(path)), port_(port), lock_(std::move(lock)) {}
  std::string path_;
  sp_port* port_ = nullptr;
  PortLock lock_;  // one user per port
  LineBuffer lines_;
};

}  // namespace flarerig
