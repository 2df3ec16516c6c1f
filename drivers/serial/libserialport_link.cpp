#include "drivers/serial/libserialport_link.h"

#include <filesystem>

#include <libserialport.h>

#include "drivers/serial/pty_link.h"

namespace flarerig {
namespace {

Error sp_error(sp_return r, const std::string& what) {
  std::string msg = what + ": ";
  if (r == SP_ERR_FAIL) {
    char* m = sp_last_error_message();
    msg += m ? m : "failed";
    sp_free_error_message(m);
  } else if (r == SP_ERR_ARG) {
    msg += "invalid argument (not a serial port libserialport knows)";
  } else if (r == SP_ERR_SUPP) {
    msg += "not supported by this port";
  } else {
    msg += "out of memory";
  }
  return {r == SP_ERR_ARG ? ErrorCode::NotFound : ErrorCode::Io, msg, r == SP_ERR_FAIL};
}

}  // namespace

Result<std::unique_ptr<SerialLink>> open_serial_link(const std::string& path, int baud) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return fail(ErrorCode::NotFound, "no serial port " + path + " (is it plugged in? see `flarerig devices`)");
  if (is_pseudo_terminal(path)) {
    auto p = PtyLink::open(path, baud);
    if (!p) return std::unexpected(p.error());
    return std::unique_ptr<SerialLink>(std::move(*p));
  }
  auto l = LibSerialPortLink::open(path, baud);
  if (!l) return std::unexpected(l.error());
  return std::unique_ptr<SerialLink>(std::move(*l));
}

Result<std::vector<SerialPortInfo>> list_serial_ports() {
  sp_port** ports = nullptr;
  const sp_return r = sp_list_ports(&ports);
  if (r != SP_OK) return std::unexpected(sp_error(r, "list serial ports"));
  std::vector<SerialPortInfo> out;
  for (int i = 0; ports[i]; ++i) {
    SerialPortInfo info;
    info.path = sp_get_port_name(ports[i]);
    if (const char* d = sp_get_port_description(ports[i])) info.description = d;
    if (sp_get_port_transport(ports[i]) == SP_TRANSPORT_USB)
      sp_get_port_usb_vid_pid(ports[i], &info.usb_vid, &info.usb_pid);
    out.push_back(info);
  }
  sp_free_port_list(ports);
  return out;
}

Result<std::unique_ptr<LibSerialPortLink>> LibSerialPortLink::open(const std::string& path, int baud) {
  sp_port* port = nullptr;
  sp_return r = sp_get_port_by_name(path.c_str(), &port);
  if (r != SP_OK) return std::unexpected(sp_error(r, "find serial port " + path));
  r = sp_open(port, SP_MODE_READ_WRITE);
  PortLock lock;
  if (r == SP_OK) {
    int fd = -1;
    sp_get_port_handle(port, &fd);
    auto l = PortLock::acquire(fd, path);  // before touching its settings: they may be another user's
    if (!l) {
      sp_close(port);
      sp_free_port(port);
      return std::unexpected(l.error());
    }
    lock = std::move(*l);
  }
  if (r == SP_OK) r = sp_set_baudrate(port, baud);
  if (r == SP_OK) r = sp_set_bits(port, 8);
  if (r == SP_OK) r = sp_set_parity(port, SP_PARITY_NONE);
  if (r == SP_OK) r = sp_set_stopbits(port, 1);
  if (r == SP_OK) r = sp_set_flowcontrol(port, SP_FLOWCONTROL_NONE);
  if (r == SP_OK) r = sp_flush(port, SP_BUF_BOTH);  // stale bytes from before the open are not replies
  if (r != SP_OK) {
    Error e = sp_error(r, "open serial port " + path);
    sp_close(port);
    sp_free_port(port);
    return std::unexpected(e);
  }
  return std::unique_ptr<LibSerialPortLink>(new LibSerialPortLink(path, port, std::move(lock)));
}

LibSerialPortLink::~LibSerialPortLink() { close(); }

void LibSerialPortLink::close() {
  if (!port_) return;
  lock_.release();
  sp_close(port_);
  sp_free_port(port_);
  port_ = nullptr;
}

Status LibSerialPortLink::write(std::string_view bytes) {
  if (!port_) return fail(ErrorCode::Disconnected, path_ + " is closed");
  const sp_return r = sp_blocking_write(port_, bytes.data(), bytes.size(), 1000);
  if (r < 0) return std::unexpected(sp_error(r, "write " + path_));
  if (static_cast<size_t>(r) != bytes.size()) return fail(ErrorCode::Timeout, "write to " + path_ + " timed out", true);
  return {};
}

Result<std::string> LibSerialPortLink::read_line(std::chrono::milliseconds timeout) {
  if (!port_) return fail(ErrorCode::Disconnected, path_ + " is closed");
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (auto line = lines_.take_line()) return *line;
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0)
      return fail(ErrorCode::Timeout, "no reply on " + path_ + " within " + std::to_string(timeout.count()) + " ms",
                  true);
    char buf[256];
    const sp_return r = sp_blocking_read_next(port_, buf, sizeof buf, static_cast<unsigned>(left.count()));
    if (r < 0) return std::unexpected(sp_error(r, "read " + path_));
    lines_.append(buf, static_cast<size_t>(r));
  }
}

}  // namespace flarerig
