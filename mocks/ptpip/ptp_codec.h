// PTP / PTP-IP byte encoding: little-endian integers, PTP strings (u8 count of UTF-16 units incl. NUL),
// u32-counted arrays, and PTP/IP packets (u32 length incl. the 8-byte header | u32 type | payload).
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig::ptpip {

using Bytes = std::vector<std::uint8_t>;

enum PacketType : std::uint32_t {
  kInitCommandRequest = 1,
  kInitCommandAck = 2,
  kInitEventRequest = 3,
  kInitEventAck = 4,
  kInitFail = 5,
  kCommandRequest = 6,
  kCommandResponse = 7,
  kEvent = 8,
  kStartData = 9,
  kData = 10,
  kCancel = 11,
  kEndData = 12,
  kProbeRequest = 13,
  kProbeResponse = 14,
};

class Writer {
 public:
  Writer& u8(std::uint8_t v) {
    b_.push_back(v);
    return *this;
  }
  Writer& u16(std::uint16_t v) { return u8(static_cast<std::uint8_t>(v & 0xff)).u8(static_cast<std::uint8_t>(v >> 8)); }
  Writer& u32(std::uint32_t v) { return u16(v & 0xffff).u16(static_cast<std::uint16_t>(v >> 16)); }
  Writer& u64(std::uint64_t v) { return u32(v & 0xffffffffu).u32(static_cast<std::uint32_t>(v >> 32)); }
  Writer& bytes(const Bytes& v) {
    b_.insert(b_.end(), v.begin(), v.end());
    return *this;
  }
  Writer& ptp_string(const std::string& ascii);  // PTP string (ASCII text is enough here)
  Writer& utf16z(const std::string& ascii);      // UTF-16LE with NUL (PTP/IP names)
  Writer& u16_array(const std::vector<std::uint16_t>& v);
  Writer& u32_array(const std::vector<std::uint32_t>& v);
  const Bytes& data() const { return b_; }
  Bytes take() { return std::move(b_); }

 private:
  Bytes b_;
};

class Reader {
 public:
  Reader(const Bytes& b, size_t at = 0) : b_(b), at_(at) {}
  std::optional<std::uint8_t> u8();
  std::optional<std::uint16_t> u16();
  std::optional<std::uint32_t> u32();
  std::optional<std::uint64_t> u64();
  size_t remaining() const { return at_ < b_.size() ? b_.size() - at_ : 0; }
  size_t position() const { return at_; }

 private:
  const Bytes& b_;
  size_t at_;
};

// A PTP/IP packet: header + payload.
Bytes packet(std::uint32_t type, const Bytes& payload);

// Decoding what a client sends (the simulator's side; the fuzz target fuzz/ptpip_fuzz.cpp feeds any bytes).
inline constexpr std::uint32_t kMaxPacket = 64u << 20;  // a length beyond this is not a PTP/IP stream
struct Packet {
  std::uint32_t type = 0;
  Bytes payload;
};
// Takes the first complete packet off the front of `stream`: nothing while its bytes have not all
// arrived; a Protocol error (the stream cannot be resynchronised: close it) for a length below the
// 8-byte header or above kMaxPacket. packet(type, payload) gives back exactly the bytes taken.
Result<std::optional<Packet>> take_packet(Bytes& stream);

// Operation Request payload: u32 data phase (1 none / in, 2 out) | u16 operation | u32 transaction |
// up to five u32 parameters (a trailing 1..3 bytes are ignored). Re-encodes to the same bytes when the
// payload is exactly that long.
struct CommandRequest {
  std::uint32_t phase = 1;
  std::uint16_t op = 0;
  std::uint32_t tid = 0;
  std::vector<std::uint32_t> params;
};
std::optional<CommandRequest> decode_command_request(const Bytes& payload);
Bytes encode_command_request(const CommandRequest& r);

// Start Data / Data / End Data payloads: u32 transaction | (Start: u64 total length) | (Data: bytes).
struct DataChunk {
  std::uint32_t tid = 0;
  Bytes data;
};
std::optional<DataChunk> decode_data_chunk(const Bytes& payload);

}  // namespace flarerig::ptpip
