// The USB plate's vendor requests (docs/usb-plate-protocol.md): shared by the driver and the fake.
#pragma once
#include <cstdint>

namespace flarerig::usb_plate {

constexpr std::uint8_t kGetInfo = 0;    // IN, 12 bytes: see Info
constexpr std::uint8_t kSetLed = 1;     // OUT, wValue = level 0..4095, wIndex = LED index (0xFFFF: all)
constexpr std::uint8_t kMove = 2;       // OUT, 8 bytes: int32 x_um, int32 y_um (little-endian)
constexpr std::uint8_t kGetStatus = 3;  // IN, 12 bytes: u8 state, u8 fault, u16 0, int32 x_um, int32 y_um
constexpr std::uint8_t kHome = 4;       // OUT, no data
constexpr std::uint8_t kStop = 5;       // OUT, no data: stop the stage, LEDs off
constexpr std::uint16_t kAllLeds = 0xFFFF;

enum State : std::uint8_t { kIdle = 0, kMoving = 1, kFault = 2, kNotHomed = 3 };

// GET_INFO: u8 protocol (1), u8 cols, u8 rows, u8 flags (bit 0: has stage), u16 pitch_um,
//           u16 travel_x_mm, u16 travel_y_mm, u16 reserved.
constexpr std::uint16_t kInfoLength = 12;
constexpr std::uint16_t kStatusLength = 12;

}  // namespace flarerig::usb_plate
