#include "mocks/ptpip/ptp_properties.h"

#include <algorithm>

namespace flarerig::ptpip {

PropertySet::PropertySet() {
  props_[kIso] = {kIso, 4, 100, 100, {100, 200, 400, 800, 1600, 3200, 6400}, true};
  // 1/10000 s units: 1/10000 s .. 30 s in the usual stops.
  props_[kExposureTime] = {kExposureTime,
                           6,
                           167,
                           167,
                           {1,   2,   5,    10,   20,   40,   80,    100,   125,   167,   250,    333,
                            500, 667, 1000, 1250, 2500, 5000, 10000, 20000, 40000, 80000, 150000, 300000},
                           true};
  props_[kFNumber] = {kFNumber, 4, 800, 800, {280, 400, 560, 800, 1100, 1600, 2200}, true};
  props_[kWhiteBalance] = {kWhiteBalance,      4,   2, 2,
                           {1, 2, 4, 5, 6, 7}, true};        // manual auto daylight fluorescent tungsten flash
  props_[kFocusMode] = {kFocusMode, 4, 2, 2, {1, 2}, true};  // manual, automatic
  props_[kExposureProgram] = {kExposureProgram, 4, 2, 2, {1, 2, 3, 4}, true};  // M P A S
}

std::vector<std::uint16_t> PropertySet::codes() const {
  std::vector<std::uint16_t> out;
  for (const auto& [c, _] : props_) out.push_back(c);
  return out;
}

const Property* PropertySet::find(std::uint16_t code) const {
  const auto it = props_.find(code);
  return it == props_.end() ? nullptr : &it->second;
}

namespace {
void put(Writer& w, std::uint16_t type, std::uint32_t v) {
  if (type == 6)
    w.u32(v);
  else
    w.u16(static_cast<std::uint16_t>(v));
}
}  // namespace

Bytes PropertySet::describe(std::uint16_t code) const {
  const Property* p = find(code);
  if (!p) return {};
  Writer w;
  w.u16(p->code).u16(p->datatype).u8(p->settable ? 1 : 0);
  put(w, p->datatype, p->factory);
  put(w, p->datatype, p->current);
  w.u8(2).u16(static_cast<std::uint16_t>(p->choices.size()));  // enumeration form
  for (auto c : p->choices) put(w, p->datatype, c);
  return w.take();
}

Bytes PropertySet::value(std::uint16_t code) const {
  const Property* p = find(code);
  if (!p) return {};
  Writer w;
  put(w, p->datatype, p->current);
  return w.take();
}

std::uint16_t PropertySet::set(std::uint16_t code, const Bytes& data, bool ignore) {
  auto it = props_.find(code);
  if (it == props_.end()) return 0x200A;
  Property& p = it->second;
  if (!p.settable) return 0x200C;
  Reader r(data);
  std::optional<std::uint32_t> v;
  if (p.datatype == 6)
    v = r.u32();
  else if (auto s = r.u16())
    v = *s;
  if (!v || std::find(p.choices.begin(), p.choices.end(), *v) == p.choices.end()) return 0x201C;
  if (!ignore) p.current = *v;
  return 0x2001;
}

ExposureSettings PropertySet::exposure() const {
  ExposureSettings e;
  e.iso = static_cast<int>(props_.at(kIso).current);
  e.shutter_s = props_.at(kExposureTime).current / 10000.0;
  e.aperture_f = props_.at(kFNumber).current / 100.0;
  switch (props_.at(kWhiteBalance).current) {
    case 1:
      e.white_balance = "manual";
      break;
    case 4:
      e.white_balance = "daylight";
      break;
    case 5:
      e.white_balance = "fluorescent";
      break;
    case 6:
      e.white_balance = "tungsten";
      break;
    case 7:
      e.white_balance = "flash";
      break;
    default:
      e.white_balance = "auto";
      break;
  }
  return e;
}

std::uint16_t property_code(const std::string& name) {
  if (name == "iso") return kIso;
  if (name == "shutterspeed") return kExposureTime;
  if (name == "f-number" || name == "aperture") return kFNumber;
  if (name == "whitebalance") return kWhiteBalance;
  if (name == "focusmode") return kFocusMode;
  if (name == "expprogram") return kExposureProgram;
  return 0;
}

}  // namespace flarerig::ptpip
