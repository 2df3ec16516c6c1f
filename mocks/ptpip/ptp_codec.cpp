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

}  // namespace flarerig::ptpip
