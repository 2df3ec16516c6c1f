#include "drivers/usb/usb_devices.h"

#include <cstdio>

#include <libusb-1.0/libusb.h>

namespace flarerig {

Result<std::vector<UsbDeviceInfo>> list_usb_devices() {
  libusb_context* ctx = nullptr;
  if (int r = libusb_init(&ctx); r != LIBUSB_SUCCESS)
    return fail(ErrorCode::Io, std::string("libusb_init: ") + libusb_strerror(r));
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  if (n < 0) {
    libusb_exit(ctx);
    return fail(ErrorCode::Io, std::string("list USB devices: ") + libusb_strerror(static_cast<int>(n)));
  }
  std::vector<UsbDeviceInfo> out;
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(list[i], &d) != LIBUSB_SUCCESS) continue;
    UsbDeviceInfo info;
    info.vid = d.idVendor;
    info.pid = d.idProduct;
    info.bus = libusb_get_bus_number(list[i]);
    info.address = libusb_get_device_address(list[i]);
    info.device_class = d.bDeviceClass;
    libusb_device_handle* h = nullptr;
    if (d.iProduct && libusb_open(list[i], &h) == LIBUSB_SUCCESS) {
      unsigned char buf[128];
      const int len = libusb_get_string_descriptor_ascii(h, d.iProduct, buf, sizeof buf);
      if (len > 0) info.product.assign(reinterpret_cast<char*>(buf), static_cast<size_t>(len));
      libusb_close(h);
    }
    out.push_back(info);
  }
  libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  return out;
}

Result<std::pair<std::uint16_t, std::uint16_t>> parse_vid_pid(const std::string& text) {
  unsigned vid = 0, pid = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%x:%x%c", &vid, &pid, &tail) != 2 || vid > 0xffff || pid > 0xffff)
    return fail(ErrorCode::BadInput, "USB device wants VID:PID in hex (e.g. 16c0:05dc), got '" + text + "'");
  return std::pair{static_cast<std::uint16_t>(vid), static_cast<std::uint16_t>(pid)};
}

}  // namespace flarerig
