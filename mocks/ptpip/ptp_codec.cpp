#include "mocks/ptpip/ptp_codec.h"

namespace flarerig::ptpip {

Writer& Writer::ptp_string(const std::string& s) {
  if (s.empty()) return u8(0);
  const size_t n = std::min<size_t>(s.size(), 254);
  u8(static_cast<std::uint8_t>(n + 1));
  for (size_t i = 0; i < n; ++i) u16(static_cast<unsigned char>(s[i]));
  return u16(0);
}

Writer& Writer::utf16z(const std::string& s) {
  for (unsigned char c : s) u16(c);
  return u16(0);
}

Writer& Writer::u16_array(const std::vector<std::uint16_t>& v) {
  u32(static_cast<std::uint32_t>(v.size()));
  for (auto x : v) u16(x);
  return *this;
}

Writer& Writer::u32_array(const std::vector<std::uint32_t>& v) {
  u32(static_cast<std::uint32_t>(v.size()));
  for (auto x : v) u32(x);
  return *this;
}

std::optional<std::uint8_t> Reader::u8() {
  if (at_ + 1 > b_.size()) return std::nullopt;
  return b_[at_++];
}
std::optional<std::uint16_t> Reader::u16() {
  auto a = u8(), b = u8();
  if (!a || !b) return std::nullopt;
  return static_cast<std::uint16_t>(*a | (*b << 8));
}
std::optional<std::uint32_t> Reader::u32() {
  auto a = u16(), b = u16();
  if (!a || !b) return std::nullopt;
  return static_cast<std::uint32_t>(*a | (static_cast<std::uint32_t>(*b) << 16));
}
std::optional<std::uint64_t> Reader::u64() {
  auto a = u32(), b = u32();
  if (!a || !b) return std::nullopt;
  return static_cast<std::uint64_t>(*a) | (static_cast<std::uint64_t>(*b) << 32);
}

Bytes packet(std::uint32_t type, const Bytes& payload) {
  Writer w;
  w.u32(static_cast<std::uint32_t>(payload.size() + 8)).u32(type).bytes(payload);
  return w.take();
}

Result<std::optional<Packet>> take_packet(Bytes& stream) {
  Reader r(stream);
  const auto len = r.u32(), type = r.u32();
  if (!len || !type) return std::optional<Packet>();
  if (*len < 8 || *len > kMaxPacket)
    return fail(ErrorCode::Protocol, "PTP/IP packet length " + std::to_string(*len) + " is not 8 .. 64 MiB");
  if (stream.size() < *len) return std::optional<Packet>();
  Packet p{*type, Bytes(stream.begin() + 8, stream.begin() + *len)};
  stream.erase(stream.begin(), stream.begin() + *len);
  return std::optional<Packet>(std::move(p));
}

std::optional<CommandRequest> decode_command_request(const Bytes& payload) {
  Reader r(payload);
  const auto phase = r.u32();
  const auto op = r.u16();
  const auto tid = r.u32();
  if (!phase || !op || !tid) return std::nullopt;
  CommandRequest c{*phase, *op, *tid, {}};
  while (r.remaining() >= 4 && c.params.size() < 5) c.params.push_back(*r.u32());
  return c;
}

Bytes encode_command_request(const CommandRequest& c) {
  Writer w;
  w.u32(c.phase).u16(c.op).u32(c.tid);
  for (auto p : c.params) w.u32(p);
  return w.take();
}

std::optional<DataChunk> decode_data_chunk(const Bytes& payload) {
  Reader r(payload);
  const auto tid = r.u32();
  if (!tid) return std::nullopt;
  return DataChunk{*tid, Bytes(payload.begin() + 4, payload.end())};
}

}  // namespace flarerig::ptpip
