// The simulated body's device properties, with the enums a real one offers: ISO, exposure time (1/10000
// s units), f-number (x100), white balance, focus mode, exposure program. Values outside the form are
// refused with InvalidDevicePropValue (0x201C), as a camera does.
#pragma once
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "drivers/core/frame.h"
#include "mocks/ptpip/ptp_codec.h"

namespace flarerig::ptpip {

enum PropCode : std::uint16_t {
  kWhiteBalance = 0x5005,
  kFNumber = 0x5007,
  kFocusMode = 0x500A,
  kExposureTime = 0x500D,
  kExposureProgram = 0x500E,
  kIso = 0x500F,
};

struct Property {
  std::uint16_t code = 0;
  std::uint16_t datatype = 4;  // 4 UINT16, 6 UINT32
  std::uint32_t factory = 0, current = 0;
  std::vector<std::uint32_t> choices;  // enum form
  bool settable = true;
};

class PropertySet {
 public:
  PropertySet();  // the factory state of the simulated body
  std::vector<std::uint16_t> codes() const;
  const Property* find(std::uint16_t code) const;
  Bytes describe(std::uint16_t code) const;  // DevicePropDesc dataset
  Bytes value(std::uint16_t code) const;     // DevicePropValue dataset
  // Returns a PTP response code: 0x2001 OK, 0x200A DevicePropNotSupported, 0x201C InvalidDevicePropValue,
  // 0x200C AccessDenied. `ignore` accepts the value (OK) and keeps the old one: the silent-refusal fault.
  std::uint16_t set(std::uint16_t code, const Bytes& data, bool ignore = false);
  // What the sensor uses now.
  ExposureSettings exposure() const;

 private:
  std::map<std::uint16_t, Property> props_;
};

// "iso", "shutterspeed", "f-number", ... (gphoto2's widget names) -> code; 0 if unknown.
std::uint16_t property_code(const std::string& name);

}  // namespace flarerig::ptpip
