#include <fmt/format.h>
#include <libusb-1.0/libusb.h>

#include "drivers/usb/usb_transport.h"

namespace flarerig {
namespace {

constexpr std::uint8_t kVendorIn = static_cast<std::uint8_t>(LIBUSB_ENDPOINT_IN) |
                                   static_cast<std::uint8_t>(LIBUSB_REQUEST_TYPE_VENDOR) |
                                   static_cast<std::uint8_t>(LIBUSB_RECIPIENT_DEVICE);
constexpr std::uint8_t kVendorOut = static_cast<std::uint8_t>(LIBUSB_ENDPOINT_OUT) |
                                    static_cast<std::uint8_t>(LIBUSB_REQUEST_TYPE_VENDOR) |
                                    static_cast<std::uint8_t>(LIBUSB_RECIPIENT_DEVICE);

class LibusbTransport final : public UsbTransport {
 public:
  LibusbTransport(libusb_context* ctx, libusb_device_handle* h, std::string serial)
      : ctx_(ctx), h_(h), serial_(std::move(serial)) {}
  ~LibusbTransport() override { close(); }
  Result<std::vector<std::uint8_t>> control_in(std::uint8_t request, std::uint16_t value, std::uint16_t index,
                                               std::uint16_t length, std::chrono::milliseconds timeout) override {
    if (!h_) return fail(ErrorCode::Disconnected, "USB plate is closed");
    std::vector<std::uint8_t> buf(length);
    const int r = libusb_control_transfer(h_, kVendorIn, request, value, index, buf.data(), length,
                                          static_cast<unsigned>(timeout.count()));
    if (r < 0) return std::unexpected(translate_libusb_error(r, fmt::format("USB request {}", request)));
    buf.resize(static_cast<size_t>(r));
    return buf;
  }
  Status control_out(std::uint8_t request, std::uint16_t value, std::uint16_t index,
                     const std::vector<std::uint8_t>& data, std::chrono::milliseconds timeout) override {
    if (!h_) return fail(ErrorCode::Disconnected, "USB plate is closed");
    std::vector<std::uint8_t> copy = data;
    const int r =
        libusb_control_transfer(h_, kVendorOut, request, value, index, copy.empty() ? nullptr : copy.data(),
                                static_cast<std::uint16_t>(copy.size()), static_cast<unsigned>(timeout.count()));
    if (r < 0) return std::unexpected(translate_libusb_error(r, fmt::format("USB request {}", request)));
    return {};
  }
  std::string serial() const override { return serial_; }
  void close() override {
    if (h_) {
      libusb_release_interface(h_, 0);
      libusb_close(h_);
      h_ = nullptr;
    }
    if (ctx_) {
      libusb_exit(ctx_);
      ctx_ = nullptr;
    }
  }

 private:
  libusb_context* ctx_;
  libusb_device_handle* h_;
  std::string serial_;
};

}  // namespace

Error translate_libusb_error(int code, const std::string& what) {
  const std::string base = what + ": " + libusb_strerror(code);
  switch (code) {
    case LIBUSB_ERROR_NO_DEVICE:
      return {ErrorCode::Disconnected, base + " (the plate was unplugged)", true};
    case LIBUSB_ERROR_TIMEOUT:
      return {ErrorCode::Timeout, base, true};
    case LIBUSB_ERROR_ACCESS:
      return {ErrorCode::Claimed,
              base + " (no permission: add a udev rule for the plate's VID:PID, or run as a member of plugdev)", false};
    case LIBUSB_ERROR_BUSY:
      return {ErrorCode::Claimed, base + " (another process or a kernel driver holds the interface)", true};
    case LIBUSB_ERROR_NOT_FOUND:
      return {ErrorCode::NotFound, base, false};
    case LIBUSB_ERROR_PIPE:
      return {ErrorCode::Protocol, base + " (the plate stalled the request: not supported by its firmware?)", false};
    default:
      return {ErrorCode::Io, base, true};
  }
}

Result<std::unique_ptr<UsbTransport>> open_libusb_transport(std::uint16_t vid, std::uint16_t pid,
                                                            const std::string& want_serial) {
  libusb_context* ctx = nullptr;
  if (int r = libusb_init(&ctx); r != LIBUSB_SUCCESS) return std::unexpected(translate_libusb_error(r, "libusb_init"));
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  if (n < 0) {
    libusb_exit(ctx);
    return std::unexpected(translate_libusb_error(static_cast<int>(n), "list USB devices"));
  }
  Error last{ErrorCode::NotFound,
             fmt::format("no USB plate {:04x}:{:04x}{} is connected (see `flarerig devices`)", vid, pid,
                         want_serial.empty() ? "" : " with serial " + want_serial),
             false};
  libusb_device_handle* found = nullptr;
  std::string serial;
  for (ssize_t i = 0; i < n && !found; ++i) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(list[i], &d) != 0 || d.idVendor != vid || d.idProduct != pid) continue;
    libusb_device_handle* h = nullptr;
    if (int r = libusb_open(list[i], &h); r != 0) {
      last = translate_libusb_error(r, "open USB plate");
      continue;
    }
    unsigned char buf[128] = {};
    if (d.iSerialNumber) {
      const int len = libusb_get_string_descriptor_ascii(h, d.iSerialNumber, buf, sizeof buf);
      serial = len > 0 ? std::string(reinterpret_cast<char*>(buf), static_cast<size_t>(len)) : "";
    }
    if (!want_serial.empty() && serial != want_serial) {
      libusb_close(h);
      continue;
    }
    libusb_set_auto_detach_kernel_driver(h, 1);
    if (int r = libusb_claim_interface(h, 0); r != 0) {
      last = translate_libusb_error(r, "claim the USB plate's interface");
      libusb_close(h);
      continue;
    }
    found = h;
  }
  libusb_free_device_list(list, 1);
  if (!found) {
    libusb_exit(ctx);
    return std::unexpected(last);
  }
  return std::unique_ptr<UsbTransport>(std::make_unique<LibusbTransport>(ctx, found, serial));
}

}  // namespace flarerig
